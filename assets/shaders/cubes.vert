#version 330 core
// One unit cube per joint, instanced: per-vertex corner and normal,
// per-instance centre (world), edge length and colour (RGBA: alpha 1 but
// for the ghosts, drawn blended).
in vec3 corner;
in vec3 normal;
in vec3 center;
in float size;
in vec4 color;
uniform mat4 view_proj;
out vec4 v_color;
out vec3 v_normal;
void main() {
    gl_Position = view_proj * vec4(center + corner * size, 1.0);
    v_color = color;
    v_normal = normal;
}
