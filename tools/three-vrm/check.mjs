// Loads VRM 1.0 avatars with @pixiv/three-vrm (the reader VRM apps use) and prints, per file,
// what it found: the VRM version, the humanoid table (bone -> glTF node index, as the loader's
// associations give it), meta, and the rest world positions of the humanoid bones.
//   node check.mjs FILE.vrm...
import * as THREE from 'three';
import { load } from './load.mjs';
import { VRMLoaderPlugin } from '@pixiv/three-vrm';

const out = [];
for (const file of process.argv.slice(2)) {
  try {
    const gltf = await load(file, [(parser) => new VRMLoaderPlugin(parser)]);
    const vrm = gltf.userData.vrm;
    if (!vrm) { out.push({ file, error: 'no VRM in the file' }); continue; }
    vrm.scene.updateMatrixWorld(true);
    const bones = {};
    const rest = {};
    for (const [name, bone] of Object.entries(vrm.humanoid.humanBones)) {
      if (!bone || !bone.node) continue;
      bones[name] = gltf.parser.associations.get(bone.node)?.nodes ?? null;
      rest[name] = bone.node.getWorldPosition(new THREE.Vector3()).toArray();
    }
    out.push({
      file,
      metaVersion: vrm.meta?.metaVersion ?? null,
      name: vrm.meta?.name ?? null,
      authors: vrm.meta?.authors ?? null,
      licenseUrl: vrm.meta?.licenseUrl ?? null,
      bones,
      rest,
    });
  } catch (e) {
    out.push({ file, error: String(e && e.stack || e) });
  }
}
process.stdout.write(JSON.stringify(out));
