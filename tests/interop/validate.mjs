// node validate.mjs FILE.glb -> the Khronos glTF validator's report as JSON on stdout
import fs from "node:fs";
import validator from "gltf-validator";

const path = process.argv[2];
const data = new Uint8Array(fs.readFileSync(path));
const report = await validator.validateBytes(data, { maxIssues: 50 });
process.stdout.write(JSON.stringify(report));
