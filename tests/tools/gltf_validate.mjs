#!/usr/bin/env node
// tests/tools/gltf_validate.mjs FILE... — runs the Khronos glTF-Validator (npm gltf-validator, pinned in
// package.json; install with `npm ci --prefix tests/tools`) on each .gltf/.glb file and prints, per file,
// the numbers of errors, warnings, infos and hints and every error and warning with its JSON pointer.
// Exit 0 when no file has an error or a warning, 1 when one does, 2 on usage problems.
import fs from 'node:fs';
import path from 'node:path';
import validator from 'gltf-validator';

const kSeverityNames = ['error', 'warning', 'info', 'hint'];

async function validateFile(file) {
  const bytes = new Uint8Array(fs.readFileSync(file));
  // External buffers and images of a .gltf resolve beside the file, as a viewer would load them.
  const externalResourceFunction = (uri) =>
    fs.promises.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri))).then((b) => new Uint8Array(b));
  return validator.validateBytes(bytes, {uri: path.basename(file), maxIssues: 1000, externalResourceFunction});
}

async function main(files) {
  if (files.length === 0 || files.includes('--help')) {
    console.error('usage: gltf_validate.mjs FILE.glb|FILE.gltf...');
    return 2;
  }
  let failed = false;
  for (const file of files) {
    if (!fs.existsSync(file)) {
      console.error(`${file}: no such file`);
      return 2;
    }
    let report;
    try {
      report = await validateFile(file);
    } catch (error) {
      console.log(`${file}: validator failed: ${error}`);
      failed = true;
      continue;
    }
    const issues = report.issues;
    console.log(`${file}: ${issues.numErrors} errors, ${issues.numWarnings} warnings, ` +
                `${issues.numInfos} infos, ${issues.numHints} hints`);
    for (const message of issues.messages) {
      const severity = kSeverityNames[message.severity] ?? String(message.severity);
      const line = `  ${severity} ${message.code}: ${message.message}${message.pointer ? ` (${message.pointer})` : ''}`;
      // Errors and warnings always; infos and hints too, so a clean file is visibly clean.
      console.log(line);
    }
    if (issues.numErrors > 0 || issues.numWarnings > 0) failed = true;
  }
  return failed ? 1 : 0;
}

process.exitCode = await main(process.argv.slice(2));
