#version 330 core
// Linear blend skinning, instanced: up to 4 influences per vertex.  Row i
// of the RGBA32F `palette` texture holds instance (character) i's joint
// palette (world @ offset, column-major mat4s, four texels per matrix) and,
// at `rigid_index`, its rigid transform, used by unweighted vertices and
// unskinned meshes.  One draw call draws every character.
in vec3 position;
in vec3 normal;
in vec4 joints;
in vec4 weights;
in float heat;              // skin weight of the selected joint (weights view)
in vec2 uv;
uniform mat4 view_proj;
uniform int rigid_index;
uniform int skinned;
uniform sampler2D palette;
out vec3 v_normal;
out float v_heat;
out vec2 v_uv;

mat4 bone(int index) {
    int base = index * 4;
    return mat4(texelFetch(palette, ivec2(base, gl_InstanceID), 0),
                texelFetch(palette, ivec2(base + 1, gl_InstanceID), 0),
                texelFetch(palette, ivec2(base + 2, gl_InstanceID), 0),
                texelFetch(palette, ivec2(base + 3, gl_InstanceID), 0));
}

void main() {
    mat4 m = bone(rigid_index);
    if (skinned == 1 && weights.x + weights.y + weights.z + weights.w > 0.0) {
        m = weights.x * bone(int(joints.x)) + weights.y * bone(int(joints.y))
          + weights.z * bone(int(joints.z)) + weights.w * bone(int(joints.w));
    }
    gl_Position = view_proj * (m * vec4(position, 1.0));
    v_normal = transpose(inverse(mat3(m))) * normal;
    v_heat = heat;
    v_uv = uv;
}
