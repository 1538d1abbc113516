// Validates glTF/GLB files with the Khronos glTF-Validator and prints one JSON
// line per file: {"file", "errors", "warnings", "infos", "hints", "messages"}.
// Exit code 0 when every file has zero errors, 1 otherwise, 2 on usage errors.
// A .gltf's external buffers and images are loaded relative to the file.
const validator = require('gltf-validator');
const fs = require('fs');
const path = require('path');

async function validate(file) {
  const bytes = new Uint8Array(fs.readFileSync(file));
  const dir = path.dirname(file);
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 1000,
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        fs.readFile(path.join(dir, decodeURIComponent(uri)), (err, data) =>
          err ? reject(err.toString()) : resolve(new Uint8Array(data)));
      }),
  });
  const i = report.issues;
  return {
    file,
    errors: i.numErrors,
    warnings: i.numWarnings,
    infos: i.numInfos,
    hints: i.numHints,
    messages: i.messages.map((m) => `[${m.severity}] ${m.code} ${m.pointer || ''}: ${m.message}`),
  };
}

(async () => {
  const files = process.argv.slice(2);
  if (files.length === 0) {
    console.error('usage: node validate.js FILE.glb|FILE.gltf...');
    process.exit(2);
  }
  let failed = false;
  for (const f of files) {
    const r = await validate(f);
    failed = failed || r.errors > 0;
    console.log(JSON.stringify(r));
  }
  process.exit(failed ? 1 : 0);
})().catch((e) => {
  console.error(`validator crashed: ${e}`);
  process.exit(2);
});
