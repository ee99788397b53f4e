// three.js's retargetClip on the same pair as `retarget transfer` (the README's performance
// peer): both files read by BVHLoader, each skeleton under a SkinnedMesh, the name map given by
// hand (the same Mixamo names), no foot IK, nothing written. The process as a whole is timed
// from outside: `npm ci && time node retarget.mjs SOURCE.bvh TARGET.bvh`.
import fs from 'fs';
import * as THREE from 'three';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';
import * as SkeletonUtils from 'three/examples/jsm/utils/SkeletonUtils.js';
const [src, tgt] = process.argv.slice(2);
const loader = new BVHLoader();
const s = loader.parse(fs.readFileSync(src, 'utf8'));
const t = loader.parse(fs.readFileSync(tgt, 'utf8'));
// three.js binds tracks by node name and reserves ':' (Mixamo's prefix): names sanitised first.
const clean = (n) => THREE.PropertyBinding.sanitizeNodeName(n);
for (const b of [...s.skeleton.bones, ...t.skeleton.bones]) b.name = clean(b.name);
for (const tr of s.clip.tracks) {
  const dot = tr.name.lastIndexOf('.');
  tr.name = clean(tr.name.slice(0, dot)) + tr.name.slice(dot);
}
const geometry = new THREE.BufferGeometry();
const mesh = new THREE.SkinnedMesh(geometry, new THREE.MeshBasicMaterial());
mesh.add(t.skeleton.bones[0]);
mesh.bind(t.skeleton);
// The source as an object holding its bones, so the mixer finds the clip's tracks by name.
const srcMesh = new THREE.SkinnedMesh(new THREE.BufferGeometry(), new THREE.MeshBasicMaterial());
srcMesh.add(s.skeleton.bones[0]);
srcMesh.bind(s.skeleton);
const names = {};
for (const b of t.skeleton.bones) names[b.name] = b.name;
const clip = SkeletonUtils.retargetClip(mesh, srcMesh, s.clip, { names, hip: clean('mixamorig:Hips') });
console.log(`retargeted ${clip.tracks.length} tracks, ${clip.duration.toFixed(2)} s`);
