// Loads VRM 1.0 avatars with @pixiv/three-vrm (the reader VRM apps use) and prints, per file,
// what it found: the VRM version, the humanoid table (bone -> glTF node index, as the loader's
// associations give it), meta, and the rest world positions of the humanoid bones. Textures are not decoded (no DOM in Node): a plugin
// hands the loader empty textures, which changes nothing in the humanoid.
//   node check.mjs FILE.vrm...
import { readFileSync } from 'node:fs';
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { VRMLoaderPlugin } from '@pixiv/three-vrm';

class NoTextures {
  constructor(parser) {
    this.parser = parser;
    this.name = 'no_textures';
    // Every path to an image (plain, WebP, KTX2) ends here.
    parser.loadTextureImage = () => Promise.resolve(new THREE.Texture());
  }
  loadTexture() { return Promise.resolve(new THREE.Texture()); }
}

function load(file) {
  const bytes = readFileSync(file);
  const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  const loader = new GLTFLoader();
  loader.register((parser) => new NoTextures(parser));
  loader.register((parser) => new VRMLoaderPlugin(parser));
  return new Promise((resolve, reject) => loader.parse(buffer, '', resolve, reject));
}

const out = [];
for (const file of process.argv.slice(2)) {
  try {
    const gltf = await load(file);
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
