#version 330 core
in vec4 v_color;
in vec3 v_normal;
uniform vec3 light_dir;   // towards the light, world space, unit
out vec4 frag_color;
void main() {
    float diffuse = max(dot(normalize(v_normal), light_dir), 0.0);
    frag_color = vec4(v_color.rgb * (0.45 + 0.55 * diffuse), v_color.a);
}
