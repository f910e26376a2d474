#version 330 core
// Coloured line segments in world space.
in vec3 position;
in vec4 color;
uniform mat4 view_proj;
out vec4 v_color;
void main() {
    gl_Position = view_proj * vec4(position, 1.0);
    v_color = color;
}
