// Loading a GLB in Node with three's GLTFLoader, shared by check.mjs and vrma.mjs. Textures are
// not decoded (no DOM in Node): every path to an image (plain, WebP, KTX2) gets an empty
// texture, which changes nothing in the humanoid or the animation.
import { readFileSync } from 'node:fs';
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';

class NoTextures {
  constructor(parser) {
    this.parser = parser;
    this.name = 'no_textures';
    parser.loadTextureImage = () => Promise.resolve(new THREE.Texture());
  }
  loadTexture() { return Promise.resolve(new THREE.Texture()); }
}

// Parses `file` with the given loader plugins (each `(parser) => plugin`).
export function load(file, plugins) {
  const bytes = readFileSync(file);
  const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  const loader = new GLTFLoader();
  loader.register((parser) => new NoTextures(parser));
  for (const p of plugins) loader.register(p);
  return new Promise((resolve, reject) => loader.parse(buffer, '', resolve, reject));
}
