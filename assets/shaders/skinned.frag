#version 330 core
in vec3 v_normal;
uniform vec3 light_dir;
uniform vec3 color;
out vec4 frag_color;
void main() {
    float diffuse = abs(dot(normalize(v_normal), light_dir));   // two-sided
    frag_color = vec4(color * (0.35 + 0.65 * diffuse), 1.0);
}
