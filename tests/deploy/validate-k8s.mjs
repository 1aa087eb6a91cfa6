// validate-k8s.mjs: offline schema validation of Kubernetes manifests (a multi-document YAML
// stream, e.g. `kubectl kustomize deploy/k8s/overlays/cpu`) against the OpenAPI schemas that
// the npm package kubernetes-models ships (no cluster needed, unlike kubectl --dry-run).
//
//   node validate-k8s.mjs FILE.yaml [FILE.yaml ...]      (or "-" for stdin)
//
// Prints one line per object ("ok Deployment/canopy-server") and exits 1 when any object fails
// its schema, has an unknown apiVersion/kind, or a field the schema does not know
// (kubernetes-models rejects additional properties, so a misspelt key fails too).
import { readFileSync } from "node:fs";
import { createRequire } from "node:module";
import YAML from "yaml";

const require = createRequire(import.meta.url);

function modelFor(apiVersion, kind) {
  // "apps/v1" -> kubernetes-models/apps/v1/Deployment; "v1" -> kubernetes-models/v1/Service
  if (!/^[a-z0-9.]+(\/v[0-9a-z]+)?$/.test(apiVersion) || !/^[A-Z][A-Za-z]+$/.test(kind)) return null;
  try {
    return require(`kubernetes-models/${apiVersion}/${kind}`)[kind];
  } catch {
    return null;
  }
}

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error("usage: node validate-k8s.mjs FILE.yaml [...] (- for stdin)");
  process.exit(2);
}
let failed = 0, checked = 0;
for (const file of files) {
  const text = readFileSync(file === "-" ? 0 : file, "utf8");
  for (const doc of YAML.parseAllDocuments(text)) {
    if (doc.errors.length) {
      console.log(`FAIL ${file}: YAML: ${doc.errors[0].message}`);
      failed++;
      continue;
    }
    const obj = doc.toJS();
    if (obj === null) continue;
    const name = `${obj.kind}/${obj.metadata?.name}`;
    const Model = modelFor(String(obj.apiVersion), String(obj.kind));
    checked++;
    if (!Model) {
      console.log(`FAIL ${name}: unknown apiVersion/kind ${obj.apiVersion} ${obj.kind}`);
      failed++;
      continue;
    }
    try {
      new Model(obj).validate();
      console.log(`ok ${name}`);
    } catch (e) {
      console.log(`FAIL ${name}: ${e.message}`);
      failed++;
    }
  }
}
if (checked === 0) {
  console.log("FAIL: no objects found");
  process.exit(1);
}
process.exit(failed ? 1 : 0);
