#!/usr/bin/env node
// The Khronos glTF-Validator on each FILE (.glb or .gltf).
//
//   node tools/gltf/validate.mjs FILE...
//
// One JSON line per file on stdout:
//   {"file", "errors", "warnings", "infos", "hints", "truncated",
//    "messages": [{"code", "message", "pointer", "severity"}, ...]}
// "messages" holds at most MAX_MESSAGES of the validator's issues, errors first
// (severity as the validator reports it: 0 error, 1 warning, 2 info, 3 hint);
// "truncated" counts those left out.  The counts are the validator's own,
// over all issues (no limit is set on them).  External URIs of a .gltf
// (buffers, images) are read relative to the file; data: URIs are the
// validator's own business.
//
// Exit status: 0 when every file has 0 errors, 1 when one has errors, 2 on
// bad usage or a file that cannot be read (its line then has "error" and no
// counts).
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import validator from 'gltf-validator';

const MAX_MESSAGES = 50;
const USAGE = 'usage: node tools/gltf/validate.mjs FILE.glb|FILE.gltf...';

function externalResources(file) {
    const folder = path.dirname(path.resolve(file));
    return (uri) => readFile(path.resolve(folder, decodeURIComponent(uri)))
        .then((data) => new Uint8Array(data.buffer, data.byteOffset, data.byteLength))
        .catch((error) => Promise.reject(String(error.message || error)));
}

async function validateOne(file) {
    let data;
    try {
        data = await readFile(file);
    } catch (error) {
        return { line: { file, error: `cannot read: ${error.message}` }, status: 2 };
    }
    let report;
    try {
        report = await validator.validateBytes(new Uint8Array(data.buffer, data.byteOffset, data.byteLength), {
            uri: path.basename(file),
            maxIssues: 0,               // unlimited: the counts cover every issue
            writeTimestamp: false,
            externalResourceFunction: externalResources(file),
        });
    } catch (error) {
        // the validator refuses input it cannot even recognise as glTF or GLB
        const message = String(error && error.message ? error.message : error);
        const line = {
            file, errors: 1, warnings: 0, infos: 0, hints: 0, truncated: 0,
            messages: [{ code: 'VALIDATOR_REJECTED', message, pointer: null, severity: 0 }],
        };
        return { line, status: 1 };
    }
    const issues = report.issues;
    const all = issues.messages
        .map((m, order) => ({ m, order }))
        .sort((a, b) => (a.m.severity - b.m.severity) || (a.order - b.order))
        .map(({ m }) => ({
            code: m.code,
            message: m.message,
            pointer: m.pointer === undefined ? (m.offset === undefined ? null : `@${m.offset}`) : m.pointer,
            severity: m.severity,
        }));
    const line = {
        file,
        errors: issues.numErrors,
        warnings: issues.numWarnings,
        infos: issues.numInfos,
        hints: issues.numHints,
        truncated: Math.max(0, all.length - MAX_MESSAGES),
        messages: all.slice(0, MAX_MESSAGES),
    };
    return { line, status: issues.numErrors > 0 ? 1 : 0 };
}

async function main(args) {
    if (args.length === 0 || args.some((a) => a === '-h' || a === '--help')) {
        console.error(USAGE);
        return 2;
    }
    let status = 0;
    for (const file of args) {
        const { line, status: one } = await validateOne(file);
        process.stdout.write(JSON.stringify(line) + '\n');
        if (line.error) console.error(`validate.mjs: ${file}: ${line.error}`);
        status = Math.max(status, one);
    }
    return status;
}

main(process.argv.slice(2)).then(
    (status) => { process.exitCode = status; },
    (error) => { console.error(`validate.mjs: ${error.stack || error}`); process.exitCode = 2; },
);
