#version 330 core
// Linear blend skinning: up to 4 influences per vertex; the joint palette
// (world @ offset, column-major mat4s) is read from a one-row RGBA32F
// texture, four texels (columns) per matrix.  Unweighted vertices and
// meshes use `rigid` instead.
in vec3 position;
in vec3 normal;
in vec4 joints;
in vec4 weights;
in float heat;              // skin weight of the selected joint (weights view)
in vec2 uv;
uniform mat4 view_proj;
uniform mat4 rigid;
uniform int skinned;
uniform sampler2D palette;
out vec3 v_normal;
out float v_heat;
out vec2 v_uv;

mat4 bone(float index) {
    int base = int(index) * 4;
    return mat4(texelFetch(palette, ivec2(base, 0), 0), texelFetch(palette, ivec2(base + 1, 0), 0),
                texelFetch(palette, ivec2(base + 2, 0), 0), texelFetch(palette, ivec2(base + 3, 0), 0));
}

void main() {
    mat4 m = rigid;
    if (skinned == 1 && weights.x + weights.y + weights.z + weights.w > 0.0) {
        m = weights.x * bone(joints.x) + weights.y * bone(joints.y)
          + weights.z * bone(joints.z) + weights.w * bone(joints.w);
    }
    gl_Position = view_proj * (m * vec4(position, 1.0));
    v_normal = transpose(inverse(mat3(m))) * normal;
    v_heat = heat;
    v_uv = uv;
}
