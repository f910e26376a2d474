#version 330 core
in vec3 v_normal;
in float v_heat;
in vec2 v_uv;
uniform vec3 light_dir;
#ifdef GHOST
flat in vec4 v_tint;      // the ghost's colour and alpha (skinned.vert)
#else
uniform vec3 color;
uniform int show_weights;
uniform int textured;
uniform sampler2D diffuse_map;
#endif
out vec4 frag_color;
void main() {
    float diffuse = abs(dot(normalize(v_normal), light_dir));   // two-sided
#ifdef GHOST
    frag_color = vec4(v_tint.rgb * (0.35 + 0.65 * diffuse), v_tint.a);
#else
    vec3 base = textured == 1 ? color * texture(diffuse_map, v_uv).rgb : color;
    if (show_weights == 1) {   // blue (0) -> green -> red (1)
        base = v_heat < 0.5 ? mix(vec3(0.1, 0.2, 0.9), vec3(0.1, 0.9, 0.2), v_heat * 2.0)
                            : mix(vec3(0.1, 0.9, 0.2), vec3(0.95, 0.15, 0.1), v_heat * 2.0 - 1.0);
    }
    frag_color = vec4(base * (0.35 + 0.65 * diffuse), 1.0);
#endif
}
