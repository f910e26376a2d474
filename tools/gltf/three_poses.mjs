#!/usr/bin/env node
// World poses of a glTF 2.0 file (.glb or .gltf) as three.js computes them.
//
//   node tools/gltf/three_poses.mjs FILE --times T1,T2,... [--clip NAME] [--no-vertices]
//
// three.js's GLTFLoader reads the file in Node (no DOM, no fetch): the file is
// repacked in memory into a GLB with one buffer (the GLB's BIN chunk, data:
// URIs and external .bin files relative to FILE, concatenated; bufferViews
// re-pointed), and images, textures and samplers are left out of that copy
// (materials keep only their names): textures cannot load in Node and do not
// move a vertex.  Then, for each animation (clip) of the file, in file order:
// the rest pose is restored, one AnimationAction plays the clip (LoopOnce,
// clampWhenFinished) and, for each time T, is reset and set to T (three.js
// clamps it to [0, duration]: the end pose is held) and the mixer applied;
// then the scene's world matrices are updated and read.
//
// Printed (one JSON object on stdout):
//   {"file", "nodes": {key: glTF node index},
//    "rest":  {"joints": {key: [x, y, z]}, "rotations": {key: [w, x, y, z]},
//              "skinned": {mesh: [[x, y, z] per vertex]}},
//    "clips": {clip: {"index", "duration", "times": [T],
//                     "joints": {key: [[x, y, z] per T]},
//                     "rotations": {key: [[w, x, y, z] per T]},
//                     "skinned": {mesh: [[[x, y, z] per vertex] per T]}}}}
// Node keys: the node's name in the file, "nodes[i]" for an unnamed node (the
// name assimp gives it) or for a later node repeating a name.  Nodes listed:
// every joint of a skin, every animated node and every named node.  Positions
// are world translations, rotations world rotations (matrixWorld decomposed,
// w >= 0).  Clip keys: the animation's name, "animations[i]" when unnamed or
// repeated.  "times" are the times asked for, as given.
// Mesh keys: the glTF mesh's name ("meshes[i]" when unnamed), "-p" appended
// for primitive p of a mesh with several (assimp's names), "@<node key>"
// appended when one mesh is drawn by several nodes.  Vertices are in the
// file's order, in world space, computed on the CPU as three.js's vertex
// shader does: Mesh.getVertexPosition (morph targets) and, for a SkinnedMesh,
// SkinnedMesh.applyBoneTransform (bindMatrix, sum over the 4 influences of
// weight * bone.matrixWorld * boneInverse, bindMatrixInverse), then the
// mesh's matrixWorld.  Only triangle meshes are listed (not points or lines).
// --no-vertices leaves "skinned" out; --clip NAME poses that clip only.
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { AnimationMixer, LoopOnce, Vector3, Quaternion } from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

const USAGE = 'usage: node tools/gltf/three_poses.mjs FILE.glb|FILE.gltf --times T1,T2,... ' +
    '[--clip NAME] [--no-vertices]';
const GLB_MAGIC = 0x46546c67;       // "glTF"
const CHUNK_JSON = 0x4e4f534a;
const CHUNK_BIN = 0x004e4942;
const ALIGN = 16;                   // every buffer starts 16-aligned in the repacked BIN

class UsageError extends Error {}

function parseArgs(argv) {
    const out = { file: null, times: null, clip: null, vertices: true };
    for (let i = 0; i < argv.length; i++) {
        const a = argv[i];
        if (a === '--times' || a === '--clip') {
            if (i + 1 >= argv.length) throw new UsageError(`${a} needs a value`);
            const value = argv[++i];
            if (a === '--clip') out.clip = value;
            else {
                out.times = value.split(',').filter((s) => s.trim() !== '').map((s) => {
                    const t = Number(s);
                    if (!Number.isFinite(t)) throw new UsageError(`--times: not a number: ${s}`);
                    return t;
                });
            }
        } else if (a === '--no-vertices') out.vertices = false;
        else if (a.startsWith('-')) throw new UsageError(`unknown option ${a}`);
        else if (out.file === null) out.file = a;
        else throw new UsageError(`one FILE only (got ${out.file} and ${a})`);
    }
    if (out.file === null) throw new UsageError('no FILE');
    if (out.times === null || out.times.length === 0) throw new UsageError('--times T1,T2,... is required');
    return out;
}

// ---- reading the file: JSON and every buffer's bytes ------------------------

function splitGlb(bytes) {
    const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    if (bytes.byteLength < 20 || view.getUint32(0, true) !== GLB_MAGIC) return null;
    const length = Math.min(view.getUint32(8, true), bytes.byteLength);
    let json = null;
    let bin = null;
    for (let offset = 12; offset + 8 <= length;) {
        const chunkLength = view.getUint32(offset, true);
        const type = view.getUint32(offset + 4, true);
        const body = bytes.subarray(offset + 8, offset + 8 + chunkLength);
        if (type === CHUNK_JSON && json === null) json = JSON.parse(new TextDecoder().decode(body));
        else if (type === CHUNK_BIN && bin === null) bin = body;
        offset += 8 + chunkLength;
    }
    if (json === null) throw new Error('GLB without a JSON chunk');
    return { json, bin };
}

function decodeDataUri(uri) {
    const comma = uri.indexOf(',');
    if (comma < 0) throw new Error(`bad data: URI (no comma): ${uri.slice(0, 40)}...`);
    const head = uri.slice(5, comma);
    const payload = uri.slice(comma + 1);
    if (/;base64$/i.test(head)) return new Uint8Array(Buffer.from(payload, 'base64'));
    return new Uint8Array(Buffer.from(decodeURIComponent(payload), 'latin1'));
}

async function readGltf(file) {
    const bytes = new Uint8Array(await readFile(file));
    const glb = splitGlb(bytes);
    const json = glb ? glb.json : JSON.parse(new TextDecoder().decode(bytes));
    const folder = path.dirname(path.resolve(file));
    const buffers = [];
    for (const [i, def] of (json.buffers || []).entries()) {
        let data;
        if (def.uri === undefined) {
            if (!glb || i !== 0 || glb.bin === null) throw new Error(`buffers[${i}] has no uri and no GLB BIN chunk`);
            data = glb.bin;
        } else if (def.uri.startsWith('data:')) {
            data = decodeDataUri(def.uri);
        } else {
            data = new Uint8Array(await readFile(path.resolve(folder, decodeURIComponent(def.uri))));
        }
        if (data.byteLength < def.byteLength) {
            throw new Error(`buffers[${i}] holds ${data.byteLength} bytes, byteLength says ${def.byteLength}`);
        }
        buffers.push(data.subarray(0, def.byteLength));
    }
    return { json, buffers };
}

// The copy three.js parses: one GLB, one buffer, no images / textures / samplers.
function repack({ json, buffers }) {
    const copy = structuredClone(json);
    const bases = [];
    let total = 0;
    for (const data of buffers) {
        total = Math.ceil(total / ALIGN) * ALIGN;
        bases.push(total);
        total += data.byteLength;
    }
    total = Math.ceil(total / 4) * 4;
    const bin = new Uint8Array(total);
    buffers.forEach((data, i) => bin.set(data, bases[i]));
    if (buffers.length) {
        copy.buffers = [{ byteLength: total }];
        for (const view of copy.bufferViews || []) {
            view.byteOffset = (view.byteOffset || 0) + bases[view.buffer];
            view.buffer = 0;
        }
    }
    delete copy.images;
    delete copy.textures;
    delete copy.samplers;
    if (copy.materials) copy.materials = copy.materials.map((m) => (m.name ? { name: m.name } : {}));
    const textureExtension = /^(KHR_texture_|EXT_texture_|KHR_materials_|EXT_materials_)/;
    for (const key of ['extensionsUsed', 'extensionsRequired']) {
        if (copy[key]) copy[key] = copy[key].filter((name) => !textureExtension.test(name));
    }
    const text = new TextEncoder().encode(JSON.stringify(copy));
    const jsonLength = Math.ceil(text.byteLength / 4) * 4;
    const hasBin = buffers.length > 0;
    const length = 12 + 8 + jsonLength + (hasBin ? 8 + total : 0);
    const out = new Uint8Array(length);
    const view = new DataView(out.buffer);
    view.setUint32(0, GLB_MAGIC, true);
    view.setUint32(4, 2, true);
    view.setUint32(8, length, true);
    view.setUint32(12, jsonLength, true);
    view.setUint32(16, CHUNK_JSON, true);
    out.fill(0x20, 20, 20 + jsonLength);            // JSON padding: spaces
    out.set(text, 20);
    if (hasBin) {
        view.setUint32(20 + jsonLength, total, true);
        view.setUint32(24 + jsonLength, CHUNK_BIN, true);
        out.set(bin, 28 + jsonLength);
    }
    return out.buffer;
}

function parseWithThree(arrayBuffer) {
    return new Promise((resolve, reject) => {
        new GLTFLoader().parse(arrayBuffer, '', resolve, reject);
    });
}

// ---- what to report ----------------------------------------------------------

function uniqueKeys(items, nameOf, fallback) {
    const used = new Set();
    return items.map((item, i) => {
        const name = nameOf(item);
        const key = name && !used.has(name) ? name : fallback(i);
        used.add(key);
        return key;
    });
}

function round(values) {
    return values.map((v) => (Object.is(v, -0) ? 0 : v));
}

function worldPose(object) {
    const position = new Vector3();
    const rotation = new Quaternion();
    const scale = new Vector3();
    object.matrixWorld.decompose(position, rotation, scale);
    const sign = rotation.w < 0 ? -1 : 1;
    return {
        position: round([position.x, position.y, position.z]),
        rotation: round([sign * rotation.w, sign * rotation.x, sign * rotation.y, sign * rotation.z]),
    };
}

function worldVertices(mesh) {
    const count = mesh.geometry.attributes.position.count;
    const v = new Vector3();
    const out = new Array(count);
    for (let i = 0; i < count; i++) {
        mesh.getVertexPosition(i, v);       // morphs; SkinnedMesh: + applyBoneTransform
        v.applyMatrix4(mesh.matrixWorld);
        out[i] = round([v.x, v.y, v.z]);
    }
    return out;
}

function describe(gltf, json) {
    const parser = gltf.parser;
    const nodeObject = new Map();           // glTF node index -> Object3D
    const meshObjects = [];                 // {object, mesh, primitive}
    gltf.scene.updateMatrixWorld(true);
    gltf.scene.traverse((object) => {
        const refs = parser.associations.get(object);
        if (!refs) return;
        if (refs.nodes !== undefined && !nodeObject.has(refs.nodes)) nodeObject.set(refs.nodes, object);
        if (object.isMesh && refs.meshes !== undefined) {
            meshObjects.push({ object, mesh: refs.meshes, primitive: refs.primitives ?? 0 });
        }
    });
    const nodeDefs = json.nodes || [];
    const nodeKeys = uniqueKeys(nodeDefs, (n) => n.name, (i) => `nodes[${i}]`);
    const wanted = new Set();
    nodeDefs.forEach((n, i) => { if (n.name) wanted.add(i); });
    for (const skin of json.skins || []) for (const j of skin.joints || []) wanted.add(j);
    for (const animation of json.animations || []) {
        for (const channel of animation.channels || []) {
            if (channel.target && channel.target.node !== undefined) wanted.add(channel.target.node);
        }
    }
    const nodes = [...wanted].filter((i) => nodeObject.has(i)).sort((a, b) => a - b)
        .map((i) => ({ index: i, key: nodeKeys[i], object: nodeObject.get(i) }));

    // a mesh object's node: itself or its nearest ancestor that is a glTF node
    const nodeOf = (object) => {
        for (let o = object; o; o = o.parent) {
            const refs = parser.associations.get(o);
            if (refs && refs.nodes !== undefined) return refs.nodes;
        }
        return -1;
    };
    const meshDefs = json.meshes || [];
    const meshNames = uniqueKeys(meshDefs, (m) => m.name, (i) => `meshes[${i}]`);
    const entries = meshObjects.map((m) => {
        const several = (meshDefs[m.mesh].primitives || []).length > 1;
        return { ...m, node: nodeOf(m.object), base: meshNames[m.mesh] + (several ? `-${m.primitive}` : '') };
    });
    entries.sort((a, b) => (a.node - b.node) || (a.mesh - b.mesh) || (a.primitive - b.primitive));
    const drawnBy = new Map();
    for (const e of entries) drawnBy.set(e.base, (drawnBy.get(e.base) || 0) + 1);
    const meshes = entries.map((e) => ({
        object: e.object,
        key: drawnBy.get(e.base) > 1 ? `${e.base}@${e.node >= 0 ? nodeKeys[e.node] : 'scene'}` : e.base,
    }));
    return { nodes, meshes };
}

function saveRest(scene) {
    const saved = [];
    scene.traverse((o) => saved.push([o, o.position.clone(), o.quaternion.clone(), o.scale.clone(),
        o.morphTargetInfluences ? o.morphTargetInfluences.slice() : null]));
    return () => {
        for (const [o, p, q, s, w] of saved) {
            o.position.copy(p);
            o.quaternion.copy(q);
            o.scale.copy(s);
            if (w) for (let i = 0; i < w.length; i++) o.morphTargetInfluences[i] = w[i];
        }
        scene.updateMatrixWorld(true);
    };
}

async function main(argv) {
    let args;
    try {
        args = parseArgs(argv);
    } catch (error) {
        if (error instanceof UsageError) {
            console.error(`three_poses.mjs: ${error.message}\n${USAGE}`);
            return 2;
        }
        throw error;
    }
    let source;
    try {
        source = await readGltf(args.file);
    } catch (error) {
        console.error(`three_poses.mjs: ${args.file}: cannot read: ${error.message}`);
        return 2;
    }
    let gltf;
    try {
        gltf = await parseWithThree(repack(source));
    } catch (error) {
        console.error(`three_poses.mjs: ${args.file}: three.js's GLTFLoader failed: ${error && error.message ? error.message : error}`);
        return 1;
    }
    const scene = gltf.scene;
    if (!scene) {
        console.error(`three_poses.mjs: ${args.file}: has no scene (three.js shows nothing to pose)`);
        return 1;
    }
    const { nodes, meshes } = describe(gltf, source.json);
    const restore = saveRest(scene);

    const rest = { joints: {}, rotations: {} };
    for (const n of nodes) {
        const pose = worldPose(n.object);
        rest.joints[n.key] = pose.position;
        rest.rotations[n.key] = pose.rotation;
    }
    if (args.vertices) {
        rest.skinned = {};
        for (const m of meshes) rest.skinned[m.key] = worldVertices(m.object);
    }

    // gltf.animations is in file order (animations[i] is clip i)
    const clipKeys = uniqueKeys(source.json.animations || [], (a) => a.name, (i) => `animations[${i}]`);
    if (args.clip !== null && !clipKeys.includes(args.clip)) {
        console.error(`three_poses.mjs: ${args.file}: no clip ${JSON.stringify(args.clip)} ` +
            `(clips: ${clipKeys.map((k) => JSON.stringify(k)).join(', ') || 'none'})`);
        return 2;
    }
    const clips = {};
    gltf.animations.forEach((clip, index) => {
        const key = clipKeys[index];
        if (args.clip !== null && key !== args.clip) return;
        restore();
        const mixer = new AnimationMixer(scene);
        const action = mixer.clipAction(clip);
        action.setLoop(LoopOnce, 1);
        action.clampWhenFinished = true;
        action.play();
        const out = { index, duration: clip.duration, times: args.times.slice(), joints: {}, rotations: {} };
        for (const n of nodes) { out.joints[n.key] = []; out.rotations[n.key] = []; }
        if (args.vertices) {
            out.skinned = {};
            for (const m of meshes) out.skinned[m.key] = [];
        }
        for (const t of args.times) {
            // reset: a LoopOnce action that reached its end is paused and would not move again
            action.reset();
            action.time = Math.min(Math.max(t, 0), clip.duration);
            mixer.update(0);
            scene.updateMatrixWorld(true);
            for (const n of nodes) {
                const pose = worldPose(n.object);
                out.joints[n.key].push(pose.position);
                out.rotations[n.key].push(pose.rotation);
            }
            if (args.vertices) for (const m of meshes) out.skinned[m.key].push(worldVertices(m.object));
        }
        action.stop();
        mixer.uncacheRoot(scene);
        clips[key] = out;
    });
    restore();

    const result = {
        file: args.file,
        nodes: Object.fromEntries(nodes.map((n) => [n.key, n.index])),
        rest,
        clips,
    };
    process.stdout.write(JSON.stringify(result) + '\n');
    return 0;
}

main(process.argv.slice(2)).then(
    (status) => { process.exitCode = status; },
    (error) => { console.error(`three_poses.mjs: ${error.stack || error}`); process.exitCode = 1; },
);
