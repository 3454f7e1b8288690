// Validate a glTF binary with the Khronos glTF validator and print its counts and
// messages as one JSON line: `node validate.js FILE.glb`. Used by the Rust tests.
const fs = require('fs');
const validator = require('gltf-validator');

const file = process.argv[2];
validator
  .validateBytes(new Uint8Array(fs.readFileSync(file)), { uri: file, maxIssues: 0 })
  .then((report) => {
    const i = report.issues;
    const messages = i.messages.slice(0, 50).map((m) => ({
      code: m.code, severity: m.severity, pointer: m.pointer, message: m.message,
    }));
    console.log(JSON.stringify({
      errors: i.numErrors, warnings: i.numWarnings, infos: i.numInfos, hints: i.numHints, messages,
    }));
  })
  .catch((e) => {
    console.error(`gltf-validator could not read ${file}: ${e}`);
    process.exit(1);
  });
