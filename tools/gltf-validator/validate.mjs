// Validates glTF 2.0 assets (.gltf or .glb) with the Khronos glTF-Validator pinned in
// package.json, for the tests (tests/integration/gltf_validator.rs) and CI.
//
//   npm ci --prefix tools/gltf-validator            # once: installs node_modules/
//   node tools/gltf-validator/validate.mjs FILE...
//
// Prints one JSON line per file, in argument order:
//   {"file", "errors", "warnings", "infos", "hints", "messages"}
// where the counts are the validator's full totals and "messages" lists the errors (severity 0)
// and warnings (severity 1), each {code, message, pointer, severity}; infos (2) and hints (3),
// such as UNSUPPORTED_EXTENSION or UNUSED_OBJECT, are only counted. Nothing is muted or
// downgraded: no ignoredIssues, onlyIssues or severityOverrides.
//
// Exit status: 0 if no file has errors, 1 if any has, 2 on a usage error or a file that cannot be
// read or that the validator refuses outright (neither glTF JSON nor GLB).

import { readFile } from 'node:fs/promises';
import path from 'node:path';
// The package is CommonJS (index.js): its exports arrive as the default import.
import validator from 'gltf-validator';

const files = process.argv.slice(2);
if (files.length === 0 || files.some((f) => f.startsWith('-'))) {
  console.error('usage: node tools/gltf-validator/validate.mjs FILE...');
  process.exit(2);
}

// Buffer is a Uint8Array subclass; hand the validator a plain Uint8Array view of the same bytes.
const toUint8Array = (buf) => new Uint8Array(buf.buffer, buf.byteOffset, buf.byteLength);

async function validateFile(file) {
  const dir = path.dirname(path.resolve(file));
  const bytes = await readFile(file); // throws (exit 2) if unreadable
  const report = await validator.validateBytes(toUint8Array(bytes), {
    uri: path.basename(file),
    maxIssues: 0, // 0 = unlimited: every message, not the first 100
    writeTimestamp: false,
    // Called for every non-data: URI (buffers, images). A missing file rejects the promise,
    // which the validator reports as an error (IO_ERROR) in the file's report.
    externalResourceFunction: async (uri) =>
      toUint8Array(await readFile(path.resolve(dir, decodeURIComponent(uri)))),
  });
  const issues = report.issues;
  return {
    file,
    errors: issues.numErrors,
    warnings: issues.numWarnings,
    infos: issues.numInfos,
    hints: issues.numHints,
    messages: issues.messages
      .filter((m) => m.severity <= 1)
      // Some messages (e.g. GLB header errors) have no pointer: null keeps the shape fixed.
      .map(({ code, message, pointer = null, severity }) => ({ code, message, pointer, severity })),
  };
}

process.exitCode = 0;
for (const file of files) {
  let result;
  try {
    result = await validateFile(file);
  } catch (err) {
    // Unreadable file, or the validator rejected the input before producing a report.
    console.error(`${file}: ${err?.message ?? err}`);
    process.exit(2);
  }
  console.log(JSON.stringify(result));
  if (result.errors > 0) process.exitCode = 1;
}
