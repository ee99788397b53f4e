//! The canonical humanoid: the VRM 1.0 humanoid bones (the Unity HumanBodyBones set) as a data
//! table. Mapper, editor and retargeter all read this one table.

use serde::Serialize;

/// Which side of the body a bone is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// On the mid-line.
    Center,
    /// The character's own left.
    Left,
    /// The character's own right.
    Right,
}

impl Side {
    /// The other side (Center stays Center).
    #[must_use]
    pub fn mirror(self) -> Self {
        match self {
            Self::Left => Self::Right,
            Self::Right => Self::Left,
            Self::Center => Self::Center,
        }
    }
}

/// UI group of a bone.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "camelCase")]
pub enum Group {
    /// Hips, spine, chest, neck.
    Torso,
    /// Head, eyes, jaw.
    Head,
    /// Shoulder to hand of one side.
    Arm,
    /// Upper leg to toes of one side.
    Leg,
    /// Fingers of one hand.
    Hand,
}

/// Index of a bone in [`HUMANOID`].
pub type Bone = usize;

/// One canonical bone.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct BoneDef {
    /// VRM 1.0 name (`leftUpperArm`).
    pub name: &'static str,
    /// Parent bone's VRM name (`None` for hips). Optional bones may be skipped in a rig: the
    /// nearest mapped ancestor then acts as parent.
    pub parent: Option<&'static str>,
    /// Body side.
    pub side: Side,
    /// UI group.
    pub group: Group,
    /// Required by VRM 1.0.
    pub required: bool,
    /// Other common names, shown in the UI (SmartBody, Unity/Godot, Mixamo, Unreal, Biped).
    pub aliases: &'static [&'static str],
}

macro_rules! bone {
    ($name:literal, $parent:expr, $side:ident, $group:ident, $req:literal, [$($a:literal),* $(,)?]) => {
        BoneDef { name: $name, parent: $parent, side: Side::$side, group: Group::$group, required: $req, aliases: &[$($a),*] }
    };
}

/// The canonical humanoid bones, parents before children.
pub const HUMANOID: &[BoneDef] = &[
    bone!("hips", None, Center, Torso, true, ["base", "Hips", "pelvis", "mixamorig:Hips", "Bip01 Pelvis"]),
    bone!("spine", Some("hips"), Center, Torso, true, ["spine1", "Spine", "spine_01", "Bip01 Spine"]),
    bone!("chest", Some("spine"), Center, Torso, false, ["spine2", "spine3", "Chest", "spine_02", "Bip01 Spine1"]),
    bone!("upperChest", Some("chest"), Center, Torso, false, ["spine4", "UpperChest", "spine_03", "Bip01 Spine2"]),
    bone!("neck", Some("upperChest"), Center, Torso, false, ["spine5", "Neck", "neck_01", "Bip01 Neck"]),
    bone!("head", Some("neck"), Center, Head, true, ["skullbase", "Head", "head", "Bip01 Head"]),
    bone!("leftEye", Some("head"), Left, Head, false, ["eyeball_left", "LeftEye"]),
    bone!("rightEye", Some("head"), Right, Head, false, ["eyeball_right", "RightEye"]),
    bone!("jaw", Some("head"), Center, Head, false, ["Jaw"]),
    bone!(
        "leftUpperLeg",
        Some("hips"),
        Left,
        Leg,
        true,
        ["l_hip", "LeftUpperLeg", "LeftUpLeg", "thigh_l", "Bip01 L Thigh"]
    ),
    bone!(
        "leftLowerLeg",
        Some("leftUpperLeg"),
        Left,
        Leg,
        true,
        ["l_knee", "LeftLowerLeg", "LeftLeg", "calf_l", "Bip01 L Calf"]
    ),
    bone!("leftFoot", Some("leftLowerLeg"), Left, Leg, true, ["l_ankle", "LeftFoot", "foot_l", "Bip01 L Foot"]),
    bone!(
        "leftToes",
        Some("leftFoot"),
        Left,
        Leg,
        false,
        ["l_forefoot", "LeftToes", "LeftToeBase", "ball_l", "Bip01 L Toe0"]
    ),
    bone!(
        "rightUpperLeg",
        Some("hips"),
        Right,
        Leg,
        true,
        ["r_hip", "RightUpperLeg", "RightUpLeg", "thigh_r", "Bip01 R Thigh"]
    ),
    bone!(
        "rightLowerLeg",
        Some("rightUpperLeg"),
        Right,
        Leg,
        true,
        ["r_knee", "RightLowerLeg", "RightLeg", "calf_r", "Bip01 R Calf"]
    ),
    bone!("rightFoot", Some("rightLowerLeg"), Right, Leg, true, ["r_ankle", "RightFoot", "foot_r", "Bip01 R Foot"]),
    bone!(
        "rightToes",
        Some("rightFoot"),
        Right,
        Leg,
        false,
        ["r_forefoot", "RightToes", "RightToeBase", "ball_r", "Bip01 R Toe0"]
    ),
    bone!(
        "leftShoulder",
        Some("upperChest"),
        Left,
        Arm,
        false,
        ["l_sternoclavicular", "LeftShoulder", "clavicle_l", "Bip01 L Clavicle"]
    ),
    bone!(
        "leftUpperArm",
        Some("leftShoulder"),
        Left,
        Arm,
        true,
        ["l_shoulder", "LeftUpperArm", "LeftArm", "upperarm_l", "Bip01 L UpperArm"]
    ),
    bone!(
        "leftLowerArm",
        Some("leftUpperArm"),
        Left,
        Arm,
        true,
        ["l_elbow", "LeftLowerArm", "LeftForeArm", "lowerarm_l", "Bip01 L Forearm"]
    ),
    bone!("leftHand", Some("leftLowerArm"), Left, Arm, true, ["l_wrist", "LeftHand", "hand_l", "Bip01 L Hand"]),
    bone!(
        "rightShoulder",
        Some("upperChest"),
        Right,
        Arm,
        false,
        ["r_sternoclavicular", "RightShoulder", "clavicle_r", "Bip01 R Clavicle"]
    ),
    bone!(
        "rightUpperArm",
        Some("rightShoulder"),
        Right,
        Arm,
        true,
        ["r_shoulder", "RightUpperArm", "RightArm", "upperarm_r", "Bip01 R UpperArm"]
    ),
    bone!(
        "rightLowerArm",
        Some("rightUpperArm"),
        Right,
        Arm,
        true,
        ["r_elbow", "RightLowerArm", "RightForeArm", "lowerarm_r", "Bip01 R Forearm"]
    ),
    bone!("rightHand", Some("rightLowerArm"), Right, Arm, true, ["r_wrist", "RightHand", "hand_r", "Bip01 R Hand"]),
    bone!(
        "leftThumbMetacarpal",
        Some("leftHand"),
        Left,
        Hand,
        false,
        ["l_thumb1", "LeftThumbProximal (Unity)", "LeftHandThumb1", "thumb_01_l", "Bip01 L Finger0"]
    ),
    bone!(
        "leftThumbProximal",
        Some("leftThumbMetacarpal"),
        Left,
        Hand,
        false,
        ["l_thumb2", "LeftHandThumb2", "thumb_02_l", "Bip01 L Finger01"]
    ),
    bone!(
        "leftThumbDistal",
        Some("leftThumbProximal"),
        Left,
        Hand,
        false,
        ["l_thumb3", "LeftHandThumb3", "thumb_03_l", "Bip01 L Finger02"]
    ),
    bone!(
        "leftIndexProximal",
        Some("leftHand"),
        Left,
        Hand,
        false,
        ["l_index1", "LeftHandIndex1", "index_01_l", "Bip01 L Finger1"]
    ),
    bone!(
        "leftIndexIntermediate",
        Some("leftIndexProximal"),
        Left,
        Hand,
        false,
        ["l_index2", "LeftHandIndex2", "index_02_l", "Bip01 L Finger11"]
    ),
    bone!(
        "leftIndexDistal",
        Some("leftIndexIntermediate"),
        Left,
        Hand,
        false,
        ["l_index3", "LeftHandIndex3", "index_03_l", "Bip01 L Finger12"]
    ),
    bone!(
        "leftMiddleProximal",
        Some("leftHand"),
        Left,
        Hand,
        false,
        ["l_middle1", "LeftHandMiddle1", "middle_01_l", "Bip01 L Finger2"]
    ),
    bone!(
        "leftMiddleIntermediate",
        Some("leftMiddleProximal"),
        Left,
        Hand,
        false,
        ["l_middle2", "LeftHandMiddle2", "middle_02_l", "Bip01 L Finger21"]
    ),
    bone!(
        "leftMiddleDistal",
        Some("leftMiddleIntermediate"),
        Left,
        Hand,
        false,
        ["l_middle3", "LeftHandMiddle3", "middle_03_l", "Bip01 L Finger22"]
    ),
    bone!(
        "leftRingProximal",
        Some("leftHand"),
        Left,
        Hand,
        false,
        ["l_ring1", "LeftHandRing1", "ring_01_l", "Bip01 L Finger3"]
    ),
    bone!(
        "leftRingIntermediate",
        Some("leftRingProximal"),
        Left,
        Hand,
        false,
        ["l_ring2", "LeftHandRing2", "ring_02_l", "Bip01 L Finger31"]
    ),
    bone!(
        "leftRingDistal",
        Some("leftRingIntermediate"),
        Left,
        Hand,
        false,
        ["l_ring3", "LeftHandRing3", "ring_03_l", "Bip01 L Finger32"]
    ),
    bone!(
        "leftLittleProximal",
        Some("leftHand"),
        Left,
        Hand,
        false,
        ["l_pinky1", "LeftHandPinky1", "pinky_01_l", "Bip01 L Finger4"]
    ),
    bone!(
        "leftLittleIntermediate",
        Some("leftLittleProximal"),
        Left,
        Hand,
        false,
        ["l_pinky2", "LeftHandPinky2", "pinky_02_l", "Bip01 L Finger41"]
    ),
    bone!(
        "leftLittleDistal",
        Some("leftLittleIntermediate"),
        Left,
        Hand,
        false,
        ["l_pinky3", "LeftHandPinky3", "pinky_03_l", "Bip01 L Finger42"]
    ),
    bone!(
        "rightThumbMetacarpal",
        Some("rightHand"),
        Right,
        Hand,
        false,
        ["r_thumb1", "RightThumbProximal (Unity)", "RightHandThumb1", "thumb_01_r", "Bip01 R Finger0"]
    ),
    bone!(
        "rightThumbProximal",
        Some("rightThumbMetacarpal"),
        Right,
        Hand,
        false,
        ["r_thumb2", "RightHandThumb2", "thumb_02_r", "Bip01 R Finger01"]
    ),
    bone!(
        "rightThumbDistal",
        Some("rightThumbProximal"),
        Right,
        Hand,
        false,
        ["r_thumb3", "RightHandThumb3", "thumb_03_r", "Bip01 R Finger02"]
    ),
    bone!(
        "rightIndexProximal",
        Some("rightHand"),
        Right,
        Hand,
        false,
        ["r_index1", "RightHandIndex1", "index_01_r", "Bip01 R Finger1"]
    ),
    bone!(
        "rightIndexIntermediate",
        Some("rightIndexProximal"),
        Right,
        Hand,
        false,
        ["r_index2", "RightHandIndex2", "index_02_r", "Bip01 R Finger11"]
    ),
    bone!(
        "rightIndexDistal",
        Some("rightIndexIntermediate"),
        Right,
        Hand,
        false,
        ["r_index3", "RightHandIndex3", "index_03_r", "Bip01 R Finger12"]
    ),
    bone!(
        "rightMiddleProximal",
        Some("rightHand"),
        Right,
        Hand,
        false,
        ["r_middle1", "RightHandMiddle1", "middle_01_r", "Bip01 R Finger2"]
    ),
    bone!(
        "rightMiddleIntermediate",
        Some("rightMiddleProximal"),
        Right,
        Hand,
        false,
        ["r_middle2", "RightHandMiddle2", "middle_02_r", "Bip01 R Finger21"]
    ),
    bone!(
        "rightMiddleDistal",
        Some("rightMiddleIntermediate"),
        Right,
        Hand,
        false,
        ["r_middle3", "RightHandMiddle3", "middle_03_r", "Bip01 R Finger22"]
    ),
    bone!(
        "rightRingProximal",
        Some("rightHand"),
        Right,
        Hand,
        false,
        ["r_ring1", "RightHandRing1", "ring_01_r", "Bip01 R Finger3"]
    ),
    bone!(
        "rightRingIntermediate",
        Some("rightRingProximal"),
        Right,
        Hand,
        false,
        ["r_ring2", "RightHandRing2", "ring_02_r", "Bip01 R Finger31"]
    ),
    bone!(
        "rightRingDistal",
        Some("rightRingIntermediate"),
        Right,
        Hand,
        false,
        ["r_ring3", "RightHandRing3", "ring_03_r", "Bip01 R Finger32"]
    ),
    bone!(
        "rightLittleProximal",
        Some("rightHand"),
        Right,
        Hand,
        false,
        ["r_pinky1", "RightHandPinky1", "pinky_01_r", "Bip01 R Finger4"]
    ),
    bone!(
        "rightLittleIntermediate",
        Some("rightLittleProximal"),
        Right,
        Hand,
        false,
        ["r_pinky2", "RightHandPinky2", "pinky_02_r", "Bip01 R Finger41"]
    ),
    bone!(
        "rightLittleDistal",
        Some("rightLittleIntermediate"),
        Right,
        Hand,
        false,
        ["r_pinky3", "RightHandPinky3", "pinky_03_r", "Bip01 R Finger42"]
    ),
];

/// Index of a bone by its VRM 1.0 name.
#[must_use]
pub fn bone(name: &str) -> Option<Bone> {
    HUMANOID.iter().position(|b| b.name == name)
}

/// The bone on the other side (`leftHand` <-> `rightHand`); centre bones map to themselves.
#[must_use]
pub fn mirror(b: Bone) -> Bone {
    let name = HUMANOID[b].name;
    let other = if let Some(rest) = name.strip_prefix("left") {
        format!("right{rest}")
    } else if let Some(rest) = name.strip_prefix("right") {
        format!("left{rest}")
    } else {
        return b;
    };
    bone(&other).unwrap_or(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_consistent() {
        assert_eq!(HUMANOID.len(), 55);
        for (i, b) in HUMANOID.iter().enumerate() {
            if let Some(p) = b.parent {
                let pi = bone(p).unwrap_or_else(|| panic!("{}: parent {p} unknown", b.name));
                assert!(pi < i, "{} listed before its parent", b.name);
            }
            assert_eq!(HUMANOID.iter().filter(|x| x.name == b.name).count(), 1);
            let m = mirror(i);
            assert_eq!(mirror(m), i);
            assert_eq!(HUMANOID[m].side, b.side.mirror());
        }
        let required: Vec<&str> = HUMANOID.iter().filter(|b| b.required).map(|b| b.name).collect();
        assert_eq!(required.len(), 15, "VRM 1.0 requires 15 bones: {required:?}");
    }

    #[test]
    fn matches_the_corpus_bone_list() {
        // The same names as ../shared/corpus/canonical-bones.txt, in the same order.
        let expected = "hips spine chest upperChest neck head leftEye rightEye jaw leftUpperLeg leftLowerLeg leftFoot leftToes rightUpperLeg rightLowerLeg rightFoot rightToes leftShoulder leftUpperArm leftLowerArm leftHand rightShoulder rightUpperArm rightLowerArm rightHand";
        let ours: Vec<&str> = HUMANOID.iter().take(25).map(|b| b.name).collect();
        assert_eq!(ours.join(" "), expected);
    }
}
