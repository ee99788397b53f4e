// Plays VRM Animation clips on a VRM 1.0 avatar the way VRM apps do (@pixiv/three-vrm-animation's
// createVRMAnimationClip on the avatar's normalized humanoid), and the same clips from a GLB of
// that avatar (our own transfer), and prints, per clip, where each puts the head, hands and feet
// frame by frame, in metres in the avatar's scene.
//   node vrma.mjs AVATAR.vrm OURS.glb CLIP.vrma...
import * as THREE from 'three';
import { load } from './load.mjs';
import { VRMLoaderPlugin } from '@pixiv/three-vrm';
import { VRMAnimationLoaderPlugin, createVRMAnimationClip } from '@pixiv/three-vrm-animation';


const BONES = ['hips', 'head', 'leftHand', 'rightHand', 'leftFoot', 'rightFoot'];
const [avatarFile, oursFile, ...vrmaFiles] = process.argv.slice(2);
const avatar = await load(avatarFile, [(p) => new VRMLoaderPlugin(p)]);
const vrm = avatar.userData.vrm;
const ours = await load(oursFile, []);
// The avatar's bone -> glTF node index; our GLB keeps the avatar's nodes.
const nodeOf = {};
for (const b of BONES) {
  const node = vrm.humanoid.getRawBoneNode(b);
  if (node) nodeOf[b] = avatar.parser.associations.get(node)?.nodes;
}
const ourNodes = await ours.parser.getDependencies('node');
const world = (obj) => obj.getWorldPosition(new THREE.Vector3()).toArray();

function play(root, clip, times, at) {
  const mixer = new THREE.AnimationMixer(root);
  const action = mixer.clipAction(clip);
  action.setLoop(THREE.LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();
  return times.map((t) => { mixer.setTime(t); return at(); });
}

const out = [];
for (const file of vrmaFiles) {
  const gltf = await load(file, [(p) => new VRMAnimationLoaderPlugin(p)]);
  for (const [i, anim] of (gltf.userData.vrmAnimations ?? []).entries()) {
    const name = gltf.animations[i].name;
    const times = Array.from(gltf.animations[i].tracks[0].times);
    const theirs = play(vrm.scene, createVRMAnimationClip(anim, vrm), times, () => {
      vrm.humanoid.update();
      vrm.scene.updateMatrixWorld(true);
      return Object.fromEntries(BONES.filter((b) => nodeOf[b] != null).map((b) => [b, world(vrm.humanoid.getRawBoneNode(b))]));
    });
    const ourClip = ours.animations.find((a) => a.name === name);
    if (!ourClip) { out.push({ file, name, error: 'no such clip in ' + oursFile }); continue; }
    const mine = play(ours.scene, ourClip, times, () => {
      ours.scene.updateMatrixWorld(true);
      return Object.fromEntries(BONES.filter((b) => nodeOf[b] != null).map((b) => [b, world(ourNodes[nodeOf[b]])]));
    });
    out.push({ file, name, times, vrma: theirs, ours: mine });
  }
}
process.stdout.write(JSON.stringify(out));
