#version 330 core
// Morph targets, then linear blend skinning, instanced: up to 4 influences
// per vertex.  Row i of the RGBA32F `palette` texture holds instance
// (character) i's joint palette (world @ offset, column-major mat4s, four
// texels per matrix) and, at `rigid_index`, its rigid transform, used by
// unweighted vertices and unskinned meshes.  One draw call draws every
// character.
//
// Compiled twice (systems/render/meshes.py): without MORPH_TARGETS for the
// meshes drawn unmorphed (no morph code at all: an unexecuted morph loop
// still cost llvmpipe ~14 % per vertex), and with it for the others.
// Morphing (relative, as glTF and three.js: in the mesh's node space,
// before skinning): position = base + sum_t w_t * dpos_t, normal likewise.
// Row i of the RG32F `morph_weights` texture holds instance i's nonzero
// weights as (target index, weight), a weight of 0 ending the row; at most
// `morph_count` of them are read.  The RGB32F `morph_deltas` texture holds
// the mesh's `morph_targets` targets: the position delta of vertex v for
// target t at texel (v % morph_width, t * morph_rows + v / morph_width),
// its normal delta `morph_targets * morph_rows` rows further down.
//
// With GHOST (the ghosts' programs, systems/render/ghosts.py) each instance
// also has a colour with alpha, texel (instance, 0) of the RGBA32F `tints`
// texture, passed to the fragment shader, which draws it shaded (no texture,
// no weights view); its normals turn with the matrix itself (no inverse).
//
// Attribute locations are fixed: all programs draw the same vertex arrays.
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec4 joints;
layout(location = 3) in vec4 weights;
layout(location = 4) in float heat;     // skin weight of the selected joint (weights view)
layout(location = 5) in vec2 uv;
uniform mat4 view_proj;
uniform int rigid_index;
uniform int skinned;
uniform sampler2D palette;
#ifdef MORPH_TARGETS
uniform int morph_count;
uniform int morph_targets;
uniform int morph_width;
uniform int morph_rows;
uniform sampler2D morph_deltas;
uniform sampler2D morph_weights;
#endif
#ifdef GHOST
uniform sampler2D tints;
flat out vec4 v_tint;
#endif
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
    vec3 p = position;
    vec3 n = normal;
#ifdef MORPH_TARGETS
    int column = gl_VertexID % morph_width;
    int row = gl_VertexID / morph_width;
    int normals = morph_targets * morph_rows;
    for (int k = 0; k < morph_count; ++k) {
        vec2 entry = texelFetch(morph_weights, ivec2(k, gl_InstanceID), 0).rg;
        if (entry.y == 0.0)
            break;
        int first = int(entry.x) * morph_rows + row;
        p += entry.y * texelFetch(morph_deltas, ivec2(column, first), 0).rgb;
        n += entry.y * texelFetch(morph_deltas, ivec2(column, first + normals), 0).rgb;
    }
#endif
    mat4 m = bone(rigid_index);
    if (skinned == 1 && weights.x + weights.y + weights.z + weights.w > 0.0) {
        m = weights.x * bone(int(joints.x)) + weights.y * bone(int(joints.y))
          + weights.z * bone(int(joints.z)) + weights.w * bone(int(joints.w));
    }
    gl_Position = view_proj * (m * vec4(p, 1.0));
#ifdef GHOST
    v_normal = mat3(m) * n;     // rotation and uniform scale (VQS): enough for a tint's shading
#else
    v_normal = transpose(inverse(mat3(m))) * n;
#endif
    v_heat = heat;
    v_uv = uv;
#ifdef GHOST
    v_tint = texelFetch(tints, ivec2(gl_InstanceID, 0), 0);
#endif
}
