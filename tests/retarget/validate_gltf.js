// Runs the Khronos glTF-Validator (npm package gltf-validator) on one .glb/.gltf file.
// Usage: NODE_PATH=<dir>/node_modules node validate_gltf.js FILE [REPORT.json]
// Prints "errors=N warnings=N infos=N hints=N" and the error messages; exit 0 when no
// errors, 1 when errors, 2 when the validator cannot run.
const fs = require('fs');
const path = require('path');
let validator;
try {
  validator = require('gltf-validator');
} catch (e) {
  console.log('gltf-validator not installed: ' + e.message);
  process.exit(2);
}
const file = process.argv[2];
const data = new Uint8Array(fs.readFileSync(file));
validator.validateBytes(data, {
  uri: path.basename(file),
  maxIssues: 200,
  externalResourceFunction: (uri) => Promise.reject('external resources are not expected: ' + uri),
}).then((report) => {
  const i = report.issues;
  console.log(`errors=${i.numErrors} warnings=${i.numWarnings} infos=${i.numInfos} hints=${i.numHints}`);
  for (const m of i.messages) {
    if (m.severity <= 1) console.log(`${m.severity === 0 ? 'ERROR' : 'WARN'} ${m.code} ${m.pointer || ''}: ${m.message}`);
  }
  if (process.argv[3]) fs.writeFileSync(process.argv[3], JSON.stringify(report, null, 1));
  process.exit(i.numErrors === 0 ? 0 : 1);
}, (err) => {
  console.log('validator failed: ' + err);
  process.exit(2);
});
