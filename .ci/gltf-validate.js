// Runs the Khronos glTF validator (npm package gltf-validator, installed by .ci/run
// into .ci/node) on one .glb or .gltf file; prints its issue counts and messages and
// exits 1 on any error.
const fs = require('fs');
const path = require('path');
const validator = require(path.join(__dirname, 'node', 'node_modules', 'gltf-validator'));
const file = process.argv[2];
validator.validateBytes(new Uint8Array(fs.readFileSync(file)), { maxIssues: 50 }).then((report) => {
  const i = report.issues;
  console.log(JSON.stringify({ errors: i.numErrors, warnings: i.numWarnings, messages: i.messages.slice(0, 10) }));
  process.exit(i.numErrors > 0 ? 1 : 0);
}).catch((e) => { console.error(String(e)); process.exit(2); });
