// Usage: node validate.mjs FILE.glb
// Prints the validator's JSON report to stdout; exit code 0 when the report has no errors,
// 1 when it has errors, 2 when the file cannot be read.
import { readFile } from 'node:fs/promises';
import validator from 'gltf-validator';

const path = process.argv[2];
let data;
try {
  data = new Uint8Array(await readFile(path));
} catch (e) {
  console.error(`cannot read ${path}: ${e.message}`);
  process.exit(2);
}
const report = await validator.validateBytes(data, {
  uri: path,
  maxIssues: 100,
  externalResourceFunction: () => Promise.reject(new Error('external resources are not allowed in a GLB')),
});
console.log(JSON.stringify(report, null, 1));
process.exit(report.issues.numErrors > 0 ? 1 : 0);
