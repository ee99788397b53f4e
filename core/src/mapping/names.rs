//! Joint names as evidence: tokens, side, and which body part a name suggests.
//!
//! Names never decide alone: the mapper uses them to break ties between hypotheses that
//! topology and geometry leave open, and to recognise helper joints. English conventions (Mixamo,
//! HumanIK, Biped, Unreal, Daz/Poser, Rigify, MakeHuman, CMU, Xsens, Neuron, SMPL, VRoid, CC) and
//! Japanese (MMD) / Chinese names are covered.

use super::profile::Side;

/// Body parts a name can point to (side-less).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Part {
    /// Hips / pelvis.
    Hips,
    /// Lower spine.
    Spine,
    /// Chest / thorax.
    Chest,
    /// Neck.
    Neck,
    /// Head.
    Head,
    /// Eye.
    Eye,
    /// Jaw.
    Jaw,
    /// Clavicle.
    Shoulder,
    /// Upper arm.
    UpperArm,
    /// Forearm.
    LowerArm,
    /// Hand / wrist.
    Hand,
    /// Thigh.
    UpperLeg,
    /// Shin.
    LowerLeg,
    /// Foot / ankle.
    Foot,
    /// Toes / ball.
    Toes,
    /// Thumb.
    Thumb,
    /// Index finger.
    Index,
    /// Middle finger.
    Middle,
    /// Ring finger.
    Ring,
    /// Little finger.
    Little,
    /// Twist, roll, IK, pole, control, end, prop or other helper joint.
    Helper,
}

/// What a name says.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NameInfo {
    /// Lower-case tokens (namespace and shared prefix removed).
    pub tokens: Vec<String>,
    /// Side named in the joint name.
    pub side: Option<Side>,
    /// Parts the name suggests, strongest first.
    pub parts: Vec<Part>,
    /// Trailing number (`Spine2` -> 2, `finger1-3` -> 3), if any.
    pub number: Option<u32>,
}

impl NameInfo {
    /// True when the name suggests `part`.
    #[must_use]
    pub fn says(&self, part: Part) -> bool {
        self.parts.contains(&part)
    }

    /// True when the name marks a helper (twist, roll, IK, end, prop...).
    #[must_use]
    pub fn is_helper(&self) -> bool {
        self.says(Part::Helper)
    }
}

/// Splits a name into lower-case tokens at separators, camelCase and letter/digit boundaries.
/// CJK characters are kept as one token per run.
#[must_use]
pub fn tokens(name: &str) -> Vec<String> {
    let chars: Vec<char> = name.chars().collect();
    let mut out = Vec::new();
    let mut cur = String::new();
    let kind = |c: char| -> u8 {
        if c.is_ascii_digit() {
            1
        } else if c.is_ascii_uppercase() {
            2
        } else if c.is_ascii_lowercase() {
            3
        } else if c.is_alphanumeric() {
            4
        } else {
            0
        }
    };
    for i in 0..chars.len() {
        let c = chars[i];
        let k = kind(c);
        if k == 0 {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
            continue;
        }
        if let Some(prev) = cur.chars().last() {
            let pk = kind(prev);
            let next_lower = chars.get(i + 1).is_some_and(|n| n.is_ascii_lowercase());
            let boundary = (pk == 3 && k == 2)
                || (pk == 2 && k == 2 && next_lower)
                || (pk == 1) != (k == 1)
                || (pk == 4) != (k == 4);
            if boundary {
                out.push(std::mem::take(&mut cur));
            }
        }
        cur.push(c);
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out.into_iter().map(|t| t.to_lowercase()).collect()
}

/// Longest prefix (ending at a separator or case change) shared by at least 80 % of the names,
/// such as `mixamorig:`, `Bip01 `, `Character1_` or `J_Bip_`; it carries no information.
#[must_use]
pub fn shared_prefix(names: &[String]) -> String {
    if names.len() < 4 {
        return String::new();
    }
    let mut best = String::new();
    let first_sep = |s: &str| -> Vec<usize> {
        let b: Vec<char> = s.chars().collect();
        let mut cuts = Vec::new();
        let mut byte = 0;
        for (i, c) in b.iter().enumerate() {
            byte += c.len_utf8();
            if matches!(c, ':' | '_' | ' ' | '|' | '-' | '.') && i > 0 {
                cuts.push(byte);
            }
        }
        cuts
    };
    let mut candidates: Vec<String> = Vec::new();
    for n in names.iter().take(8) {
        for cut in first_sep(n) {
            candidates.push(n[..cut].to_string());
        }
    }
    for c in candidates {
        let share = names.iter().filter(|n| n.starts_with(&c)).count() as f32 / names.len() as f32;
        if share >= 0.8 && c.len() > best.len() {
            best = c;
        }
    }
    best
}

fn side_of(tokens: &[String], raw: &str) -> Option<Side> {
    if raw.contains('左') {
        return Some(Side::Left);
    }
    if raw.contains('右') {
        return Some(Side::Right);
    }
    for t in tokens {
        match t.as_str() {
            "l" | "left" | "lft" | "lt" => return Some(Side::Left),
            "r" | "right" | "rgt" | "rt" => return Some(Side::Right),
            _ => {}
        }
    }
    // Glued prefixes: lhand, rfoot, lshldr, lthigh, lcollar (CMU, Poser, Daz).
    for t in tokens {
        for (p, side) in [("left", Side::Left), ("right", Side::Right), ("l", Side::Left), ("r", Side::Right)] {
            if let Some(rest) = t.strip_prefix(p)
                && rest.len() >= 3
                && part_words(rest).is_some()
            {
                return Some(side);
            }
        }
    }
    None
}

/// Parts suggested by one token (English).
fn part_words(t: &str) -> Option<&'static [Part]> {
    use Part::*;
    Some(match t {
        "hips" | "hip" | "pelvis" | "pelv" | "cog" => &[Hips],
        "spine" | "spn" | "torso" | "back" | "lowerback" | "ab" | "abdomen" | "abdomen2" | "waist" | "belly"
        | "stomach" | "tummy" => &[Spine],
        "chest" | "thorax" | "upperback" | "breastbone" | "sternum" | "ribcage" | "ribs" => &[Chest],
        "neck" | "lowerneck" | "upperneck" | "nck" => &[Neck],
        "head" | "skull" | "skullbase" | "cranium" | "hed" => &[Head],
        "eye" | "eyeball" | "eyes" => &[Eye],
        "jaw" | "chin" | "mandible" => &[Jaw],
        "clavicle" | "collar" | "clav" | "collarbone" | "sternoclavicular" | "scapula" => &[Shoulder],
        "shoulder" | "shldr" => &[Shoulder, UpperArm],
        "humerus" | "uparm" | "upperarm" | "bicep" | "biceps" | "arm" => &[UpperArm],
        "forearm" | "lowarm" | "lowerarm" | "elbow" | "radius" | "ulna" | "foretwist" => &[LowerArm],
        "hand" | "wrist" | "palm" | "carpal" => &[Hand],
        "thigh" | "femur" | "upleg" | "upperleg" | "uprleg" => &[UpperLeg],
        "shin" | "calf" | "knee" | "tibia" | "lowleg" | "lowerleg" | "crus" => &[LowerLeg],
        "leg" => &[LowerLeg, UpperLeg],
        "foot" | "ankle" | "heel" | "tarsal" => &[Foot],
        "toe" | "toes" | "ball" | "forefoot" | "toebase" | "phalanges" => &[Toes],
        "thumb" | "thb" | "pollex" => &[Thumb],
        "index" | "pointer" | "forefinger" | "ind" => &[Index],
        "middle" | "mid" | "mdl" => &[Middle],
        "ring" | "annular" => &[Ring],
        "pinky" | "pinkie" | "little" | "small" | "pinky1" => &[Little],
        "twist" | "roll" | "tw" | "helper" | "ik" | "pole" | "polevector" | "target" | "ctrl" | "control" | "nub"
        | "end" | "top" | "tip" | "site" | "dummy" | "prop" | "weapon" | "null" | "socket" | "attach" | "rigmesh"
        | "corrective" | "share" | "bend" | "buttock" | "breast" | "hair" | "ear" | "ears" | "tail" | "cloth"
        | "skirt" | "coat" | "scarf" | "hat" | "cape" | "locator" | "effector" | "endsite" | "goal" | "aux" | "dyn" => {
            &[Helper]
        }
        _ => return None,
    })
}

/// Parts suggested by CJK text (MMD Japanese and Chinese).
fn cjk_parts(raw: &str) -> Vec<Part> {
    use Part::*;
    // Matched longest first: 足首 (ankle) before 足 (leg) and 首 (neck), 手首 (wrist) before 手.
    const TABLE: &[(&str, Part)] = &[
        ("下半身", Hips),
        ("センター", Hips),
        ("臀", Hips),
        ("髋", Hips),
        ("骨盆", Hips),
        ("上半身2", Chest),
        ("上半身", Spine),
        ("脊", Spine),
        ("胸", Chest),
        ("首", Neck),
        ("颈", Neck),
        ("脖", Neck),
        ("頭", Head),
        ("头", Head),
        ("目", Eye),
        ("眼", Eye),
        ("顎", Jaw),
        ("下巴", Jaw),
        ("肩", Shoulder),
        ("ひじ", LowerArm),
        ("肘", LowerArm),
        ("前臂", LowerArm),
        ("小臂", LowerArm),
        ("上臂", UpperArm),
        ("大臂", UpperArm),
        ("腕", UpperArm),
        ("手首", Hand),
        ("親指", Thumb),
        ("人指", Index),
        ("人差指", Index),
        ("中指", Middle),
        ("薬指", Ring),
        ("小指", Little),
        ("拇指", Thumb),
        ("食指", Index),
        ("无名指", Ring),
        ("手", Hand),
        ("足首", Foot),
        ("つま先", Toes),
        ("趾", Toes),
        ("ひざ", LowerLeg),
        ("膝", LowerLeg),
        ("小腿", LowerLeg),
        ("大腿", UpperLeg),
        ("脚", Foot),
        ("踝", Foot),
        ("足", UpperLeg),
        ("捩", Helper),
        ("ＩＫ", Helper),
        ("先", Helper),
    ];
    // Every word of the table is written in CJK (or full-width) characters.
    if raw.is_ascii() {
        return Vec::new();
    }
    // Longest words first, sorted once.
    static SORTED: std::sync::OnceLock<Vec<&'static (&'static str, Part)>> = std::sync::OnceLock::new();
    let table = SORTED.get_or_init(|| {
        let mut t: Vec<&(&str, Part)> = TABLE.iter().collect();
        t.sort_by_cached_key(|(w, _)| std::cmp::Reverse(w.chars().count()));
        t
    });
    let mut rest = raw.to_string();
    let mut out = Vec::new();
    for (word, part) in table.iter().copied() {
        if rest.contains(word) {
            if !out.contains(part) {
                out.push(*part);
            }
            rest = rest.replace(word, " ");
        }
    }
    out
}

/// Reads one joint name. `prefix` is the shared prefix to ignore (see [`shared_prefix`]).
#[must_use]
pub fn read(name: &str, prefix: &str) -> NameInfo {
    let stripped = name.strip_prefix(prefix).unwrap_or(name);
    // Namespaces: keep what follows the last ':' or '|'.
    let stripped = stripped.rsplit([':', '|']).next().unwrap_or(stripped);
    let toks = tokens(stripped);
    let side = side_of(&toks, stripped);
    let mut parts: Vec<Part> = Vec::new();
    fn add(parts: &mut Vec<Part>, p: Part) {
        if !parts.contains(&p) {
            parts.push(p);
        }
    }
    // Compound words first: "up leg", "upper arm", "fore arm", "lower leg", "toe base", "in hand".
    let joined: Vec<String> = toks.windows(2).map(|w| format!("{}{}", w[0], w[1])).collect();
    for j in &joined {
        if let Some(ps) = part_words(j) {
            for p in ps {
                add(&mut parts, *p);
            }
        }
    }
    for (i, t) in toks.iter().enumerate() {
        let t = t.as_str();
        // A single l/r token is a side, not a word.
        if matches!(t, "l" | "r") {
            continue;
        }
        let word = part_words(t).or_else(|| {
            // Glued side prefix (lhand) or a plural/suffix (fingers, thighs).
            ["left", "right", "l", "r"]
                .iter()
                .find_map(|p| t.strip_prefix(p).filter(|r| r.len() >= 3).and_then(part_words))
                .or_else(|| t.strip_suffix('s').and_then(part_words))
        });
        if let Some(ps) = word {
            // "up"/"low"/"upper"/"lower" before arm/leg already handled as a compound.
            let prev = if i > 0 { toks[i - 1].as_str() } else { "" };
            let compound_done = matches!(prev, "up" | "upper" | "low" | "lower" | "fore") && matches!(t, "arm" | "leg");
            if !compound_done {
                for p in ps {
                    add(&mut parts, *p);
                }
            }
        }
        match t {
            "finger" | "fingers" | "fing" => {}
            // Finger metacarpals are not canonical bones, but VRM's thumb metacarpal is.
            "metacarpal" if !toks.iter().any(|x| x == "thumb") => add(&mut parts, Part::Helper),
            "inhand" | "metatarsal" | "carpals" => add(&mut parts, Part::Helper),
            _ => {}
        }
    }
    if toks.iter().any(|t| t == "in") && toks.iter().any(|t| t == "hand") && toks.len() > 2 {
        // "LeftInHandIndex": a metacarpal, not the hand.
        parts.retain(|p| *p != Part::Hand);
        add(&mut parts, Part::Helper);
    }
    for p in cjk_parts(stripped) {
        add(&mut parts, p);
    }
    // A leading double underscore marks a hidden helper (MakeHuman's __Clavicle_L and others).
    if stripped.starts_with("__") {
        add(&mut parts, Part::Helper);
    }
    // SmartBody calls the hips "base"; elsewhere "base" qualifies another word (ToeBase).
    if toks.len() == 1 && toks[0] == "base" {
        add(&mut parts, Part::Hips);
    }
    // A finger named after the hand (LeftHandIndex1, RightHandThumb2) is not the hand.
    let finger = |p: &Part| matches!(p, Part::Thumb | Part::Index | Part::Middle | Part::Ring | Part::Little);
    if parts.iter().any(finger) {
        parts.retain(|p| *p != Part::Hand);
    }
    // "FingerBase" and the like: the shared base of the fingers, a helper.
    if toks.iter().any(|t| t.starts_with("finger")) && toks.iter().any(|t| t == "base") {
        add(&mut parts, Part::Helper);
    }
    let number = toks.iter().rev().find_map(|t| t.parse::<u32>().ok());
    NameInfo { tokens: toks, side, parts, number }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokenises_conventions() {
        assert_eq!(tokens("mixamorig:LeftUpLeg"), ["mixamorig", "left", "up", "leg"]);
        assert_eq!(tokens("Bip01 L Thigh"), ["bip", "01", "l", "thigh"]);
        assert_eq!(tokens("upper_arm.L"), ["upper", "arm", "l"]);
        assert_eq!(tokens("LThumb"), ["l", "thumb"]);
        assert_eq!(tokens("lShldr"), ["l", "shldr"]);
        assert_eq!(tokens("finger1-3.l"), ["finger", "1", "3", "l"]);
        assert_eq!(tokens("左ひじ"), ["左ひじ"]);
    }

    #[test]
    fn reads_parts_and_sides() {
        let n = read("mixamorig:LeftForeArm", "mixamorig:");
        assert_eq!(n.side, Some(Side::Left));
        assert!(n.says(Part::LowerArm));
        let n = read("Bip01 R Calf", "Bip01 ");
        assert_eq!(n.side, Some(Side::Right));
        assert!(n.says(Part::LowerLeg));
        let n = read("lhand", "");
        assert_eq!(n.side, Some(Side::Left));
        assert!(n.says(Part::Hand));
        let n = read("upperarm_twist_01_l", "");
        assert!(n.is_helper() && n.says(Part::UpperArm));
        assert!(read("LeftInHandIndex", "").is_helper());
        assert!(!read("LeftInHandIndex", "").says(Part::Hand));
        assert!(read("HeadTop_End", "").is_helper());
        let n = read("左ひじ", "");
        assert_eq!(n.side, Some(Side::Left));
        assert_eq!(n.parts, vec![Part::LowerArm]);
        let n = read("左足首", "");
        assert_eq!(n.parts, vec![Part::Foot]);
        assert_eq!(read("上半身", "").parts, vec![Part::Spine]);
        assert_eq!(read("Spine2", "").number, Some(2));
        assert!(read("LeftUpLeg", "").says(Part::UpperLeg));
        assert!(!read("LeftUpLeg", "").says(Part::LowerLeg));
    }

    #[test]
    fn finds_shared_prefixes() {
        let names: Vec<String> =
            ["mixamorig:Hips", "mixamorig:Spine", "mixamorig:Head", "mixamorig:LeftArm", "LeftEye"]
                .iter()
                .map(|s| s.to_string())
                .collect();
        assert_eq!(shared_prefix(&names), "mixamorig:");
        let none: Vec<String> = ["Hips", "Spine", "Head", "LeftArm"].iter().map(|s| s.to_string()).collect();
        assert_eq!(shared_prefix(&none), "");
    }
}
