//! The automatic face map: each canonical shape ([`super::FACE_SHAPES`]) from what the character
//! has, best evidence first.
//!
//! 1. VRM expression presets (the file says what they are): confidence 1.
//! 2. Morph targets and custom expressions by name: the Oculus visemes (`viseme_aa`, VRChat's
//!    `vrc.v_aa`), the ARKit blendshapes (`jawOpen`, `eyeBlinkLeft`, pairs such as
//!    `eyeLookUpLeft` + `eyeLookUpRight`), VRoid's `Fcl_` shapes, Ready Player Me's short set
//!    (`mouthOpen`, `mouthSmile`, `eyesClosed`) and plain names (`ah`, `blink_left`, `Angry`).
//! 3. The jaw joint, for jaw open.
//! 4. What is still missing, approximated from what was found, flagged `derived` with a lower
//!    confidence: jaw open from the `aa` vowel and back, the vowels from the jaw, the consonant
//!    visemes from the vowels, both eyes' blink from each eye's, the closed-lip visemes and
//!    silence as the rest face.
//!
//! Every entry names what drives it, why, and the runner-up where there was one.

use super::{FACE_SHAPES, FaceGroup, face_shape, sources::FaceSources, sources::MorphBind};

/// One canonical shape and what makes it on this character.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceEntry {
    /// The canonical shape's name.
    pub shape: &'static str,
    /// Its group.
    pub group: FaceGroup,
    /// The morph targets it sets, with weights (empty for the rest face or a jaw-only shape).
    pub binds: Vec<MorphBind>,
    /// How far it opens the jaw joint, 0..1 of a full opening, where the jaw drives it.
    pub jaw: Option<f32>,
    /// The VRM expression that is this shape, where one is.
    pub expression: Option<String>,
    /// What drives it, in words (`VRM 1.0 expression 'aa'`, `morph 'mouthOpen' on 4 meshes`).
    pub found: String,
    /// 0..1.
    pub confidence: f32,
    /// Why it was chosen.
    pub reason: String,
    /// The next best source, where there was one.
    pub runner_up: Option<String>,
    /// Approximated from other shapes rather than found.
    pub derived: bool,
}

/// A character's face map.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaceMap {
    /// One entry per canonical shape the character can make, in [`FACE_SHAPES`] order.
    pub entries: Vec<FaceEntry>,
    /// One line on what was found (or that there is no face).
    pub summary: String,
}

impl FaceMap {
    /// The entry of a canonical shape.
    #[must_use]
    pub fn get(&self, shape: &str) -> Option<&FaceEntry> {
        self.entries.iter().find(|e| e.shape == shape)
    }

    /// Whether the character has anything of a face.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

/// A candidate source for one shape.
#[derive(Clone, Debug)]
struct Cand {
    binds: Vec<MorphBind>,
    jaw: Option<f32>,
    expression: Option<String>,
    found: String,
    confidence: f32,
    reason: String,
    derived: bool,
}

/// The canonical shape of a VRM 1.0 expression preset.
fn preset_shape(p: &str) -> Option<&'static str> {
    Some(match p {
        "aa" => "aa",
        "ih" => "I",
        "ou" => "U",
        "ee" => "E",
        "oh" => "O",
        "blink" | "blinkLeft" | "blinkRight" | "happy" | "angry" | "sad" | "relaxed" | "surprised" | "lookUp"
        | "lookDown" | "lookLeft" | "lookRight" => face_shape(p)?.name,
        _ => return None,
    })
}

/// A name lower-cased, after its last `.` (`blendShape1.jawOpen`, `vrc.v_aa`), without VRoid's
/// `Fcl_` prefix, letters and digits only.
fn normalize(name: &str) -> String {
    let tail = name.rsplit(['.', ':', '|']).next().unwrap_or(name);
    let n: String = tail.chars().filter(char::is_ascii_alphanumeric).map(|c| c.to_ascii_lowercase()).collect();
    n.strip_prefix("fcl").map_or(n.clone(), str::to_string)
}

/// The canonical shape a single (normalized) name says, with a confidence and the convention.
fn name_shape(n: &str) -> Option<(&'static str, f32, &'static str)> {
    const VISEMES: [(&str, &str); 15] = [
        ("sil", "sil"),
        ("pp", "PP"),
        ("ff", "FF"),
        ("th", "TH"),
        ("dd", "DD"),
        ("kk", "kk"),
        ("ch", "CH"),
        ("ss", "SS"),
        ("nn", "nn"),
        ("rr", "RR"),
        ("aa", "aa"),
        ("e", "E"),
        ("i", "I"),
        ("o", "O"),
        ("u", "U"),
    ];
    for (key, shape) in VISEMES {
        if n.strip_prefix("viseme").or_else(|| n.strip_prefix('v')) == Some(key) {
            return Some((shape, 0.95, "an Oculus viseme"));
        }
    }
    let table: &[(&[&str], &str, f32, &str)] = &[
        (&["a", "aa", "ah", "mtha"], "aa", 0.85, "the vowel a"),
        (&["i", "ih", "mthi"], "I", 0.85, "the vowel i"),
        (&["u", "uu", "ou", "mthu"], "U", 0.85, "the vowel u"),
        (&["e", "ee", "eh", "mthe"], "E", 0.85, "the vowel e"),
        (&["o", "oh", "mtho"], "O", 0.85, "the vowel o"),
        (&["jawopen"], "jawOpen", 0.95, "the ARKit blendshape"),
        (&["mouthopen", "openmouth"], "jawOpen", 0.85, "an open mouth"),
        (&["eyeblinkleft"], "blinkLeft", 0.95, "the ARKit blendshape"),
        (&["eyeblinkright"], "blinkRight", 0.95, "the ARKit blendshape"),
        (
            &["blinkleft", "blinkl", "eyeblinkl", "eyecloseleft", "eyeclosel", "winkleft"],
            "blinkLeft",
            0.85,
            "a left blink",
        ),
        (
            &["blinkright", "blinkr", "eyeblinkr", "eyecloseright", "eyecloser", "winkright"],
            "blinkRight",
            0.85,
            "a right blink",
        ),
        (
            &["blink", "eyesclosed", "eyeclosed", "eyeclose", "eyesclose", "closeeyes", "blinkboth"],
            "blink",
            0.85,
            "closed eyes",
        ),
        (&["happy", "joy", "alljoy", "happiness"], "happy", 0.85, "the emotion"),
        (&["mouthsmile", "smile"], "happy", 0.7, "a smile (the mouth, not the whole face)"),
        (&["angry", "allangry", "anger"], "angry", 0.85, "the emotion"),
        (&["sad", "sorrow", "allsorrow", "sadness"], "sad", 0.85, "the emotion"),
        (&["relaxed", "fun", "allfun", "calm"], "relaxed", 0.8, "the emotion"),
        (&["surprised", "allsurprised", "surprise", "shocked"], "surprised", 0.85, "the emotion"),
        (&["lookup", "eyeslookup", "eyelookup"], "lookUp", 0.85, "a look direction"),
        (&["lookdown", "eyeslookdown", "eyelookdown"], "lookDown", 0.85, "a look direction"),
        (&["lookleft", "eyeslookleft", "eyelookleft"], "lookLeft", 0.85, "a look direction"),
        (&["lookright", "eyeslookright", "eyelookright"], "lookRight", 0.85, "a look direction"),
    ];
    table.iter().find(|(keys, ..)| keys.contains(&n)).map(|(_, s, c, why)| (*s, *c, *why))
}

/// Shapes made of two named targets together (the ARKit set has no single one for them).
const PAIRS: &[(&str, &str, &str, f32, &str)] = &[
    ("blink", "eyeblinkleft", "eyeblinkright", 0.9, "both ARKit eye blinks"),
    ("lookUp", "eyelookupleft", "eyelookupright", 0.9, "both ARKit eyes up"),
    ("lookDown", "eyelookdownleft", "eyelookdownright", 0.9, "both ARKit eyes down"),
    ("lookLeft", "eyelookoutleft", "eyelookinright", 0.9, "the ARKit left eye out and right eye in"),
    ("lookRight", "eyelookinleft", "eyelookoutright", 0.9, "the ARKit left eye in and right eye out"),
    ("happy", "mouthsmileleft", "mouthsmileright", 0.6, "both ARKit smiles (the mouth, not the whole face)"),
];

/// Consonant visemes approximated from the vowels: (shape, [(vowel, weight)]). Lips rounded for
/// r and ch, spread for s and the stops, a small opening for the tongue consonants.
const FROM_VOWELS: &[(&str, &[(&str, f32)])] = &[
    ("FF", &[("I", 0.4)]),
    ("TH", &[("E", 0.4), ("aa", 0.2)]),
    ("DD", &[("E", 0.5), ("aa", 0.2)]),
    ("kk", &[("E", 0.5), ("aa", 0.3)]),
    ("CH", &[("I", 0.6), ("U", 0.3)]),
    ("SS", &[("I", 0.7)]),
    ("nn", &[("E", 0.4), ("aa", 0.1)]),
    ("RR", &[("O", 0.5), ("U", 0.2)]),
];

/// How far each vowel opens the jaw, approximated from jaw open alone.
const VOWEL_JAW: &[(&str, f32)] = &[("aa", 1.0), ("O", 0.6), ("E", 0.5), ("I", 0.3), ("U", 0.3)];

fn describe_binds(name: &str, binds: &[MorphBind]) -> String {
    if binds.len() == 1 { format!("morph '{name}'") } else { format!("morph '{name}' on {} meshes", binds.len()) }
}

/// The automatic face map of a character's face sources.
#[must_use]
pub fn auto_face_map(src: &FaceSources) -> FaceMap {
    let mut cands = candidates(src);
    let mut chosen: Vec<Option<Cand>> = vec![None; FACE_SHAPES.len()];
    let mut runner: Vec<Option<String>> = vec![None; FACE_SHAPES.len()];
    for (i, list) in cands.iter_mut().enumerate() {
        // Best first; of equals, the one that binds something.
        list.sort_by(|a, b| {
            b.confidence.total_cmp(&a.confidence).then(b.binds.len().min(1).cmp(&a.binds.len().min(1)))
        });
        let mut it = list.iter();
        chosen[i] = it.next().cloned();
        runner[i] = chosen[i]
            .as_ref()
            .and_then(|c| it.find(|o| o.found != c.found))
            .map(|o| format!("{} ({:.2})", o.found, o.confidence));
    }
    derive(&mut chosen);
    let entries: Vec<FaceEntry> = FACE_SHAPES
        .iter()
        .zip(chosen)
        .zip(runner)
        .filter_map(|((s, c), runner_up)| {
            let c = c?;
            Some(FaceEntry {
                shape: s.name,
                group: s.group,
                binds: c.binds,
                jaw: c.jaw,
                expression: c.expression,
                found: c.found,
                confidence: c.confidence,
                reason: c.reason,
                runner_up,
                derived: c.derived,
            })
        })
        .collect();
    let summary = summary(src, &entries);
    FaceMap { entries, summary }
}

/// Every candidate per canonical shape (steps 1 to 3 of the module notes), in [`FACE_SHAPES`]
/// order, unsorted.
fn candidates(src: &FaceSources) -> Vec<Vec<Cand>> {
    let mut cands: Vec<Vec<Cand>> = vec![Vec::new(); FACE_SHAPES.len()];
    let slot = |shape: &str| FACE_SHAPES.iter().position(|s| s.name == shape);
    let push = |cands: &mut Vec<Vec<Cand>>, shape: &str, c: Cand| {
        if let Some(i) = slot(shape) {
            cands[i].push(c);
        }
    };
    // 1. VRM presets, and custom expressions by name.
    for e in &src.expressions {
        let by_preset = e.preset.as_deref().and_then(preset_shape);
        let (shape, confidence, why) = match by_preset {
            Some(s) => (s, 1.0, format!("the {} preset '{}'", e.source, e.preset.as_deref().unwrap_or(""))),
            None if e.preset.is_some() => continue,
            None => match name_shape(&normalize(&e.name)) {
                Some((s, c, why)) => (s, c * 0.95, format!("a custom {} expression named as {why}", e.source)),
                None => continue,
            },
        };
        let mut reason = why;
        if e.binds.is_empty() {
            reason += if e.material_binds {
                "; it changes materials only, which a VRM player shows and a plain glTF reader does not"
            } else {
                "; it binds no morph target"
            };
        }
        let c = Cand {
            binds: e.binds.clone(),
            jaw: None,
            expression: Some(e.name.clone()),
            found: format!("{} expression '{}'", e.source, e.name),
            confidence,
            reason,
            derived: false,
        };
        push(&mut cands, shape, c);
    }
    // 2. Named morph targets, alone and in pairs.
    let named = src.named_targets();
    for (name, binds) in &named {
        if let Some((shape, confidence, why)) = name_shape(&normalize(name)) {
            let c = Cand {
                binds: binds.clone(),
                jaw: None,
                expression: None,
                found: describe_binds(name, binds),
                confidence,
                reason: format!("named as {why}"),
                derived: false,
            };
            push(&mut cands, shape, c);
        }
    }
    let find = |key: &str| named.iter().find(|(n, _)| normalize(n) == key);
    for (shape, a, b, confidence, why) in PAIRS {
        if let (Some((na, ba)), Some((nb, bb))) = (find(a), find(b)) {
            let c = Cand {
                binds: ba.iter().chain(bb).copied().collect(),
                jaw: None,
                expression: None,
                found: format!("morphs '{na}' + '{nb}'"),
                confidence: *confidence,
                reason: format!("named as {why}"),
                derived: false,
            };
            push(&mut cands, shape, c);
        }
    }
    // 3. The jaw joint.
    if let Some(jaw) = &src.jaw_name {
        let c = Cand {
            binds: Vec::new(),
            jaw: Some(1.0),
            expression: None,
            found: format!("jaw joint '{jaw}'"),
            confidence: 0.7,
            reason: "the joint map's jaw, rotated open".into(),
            derived: false,
        };
        push(&mut cands, "jawOpen", c);
    }
    cands
}

/// Puts the entries set by hand over `face`: each canonical shape in `overrides` is made by the
/// morph targets of that name (every mesh's), confidence 1, or left out where the name is empty
/// (the artist says the character has no such shape). A name the character has no target of
/// leaves the automatic entry and says so in its reason.
pub fn apply_overrides(face: &mut FaceMap, src: &FaceSources, overrides: &std::collections::BTreeMap<String, String>) {
    if overrides.is_empty() {
        return;
    }
    let named = src.named_targets();
    for (shape, name) in overrides {
        let Some(s) = face_shape(shape) else { continue };
        let at = face.entries.iter().position(|e| e.shape == s.name);
        if name.is_empty() {
            if let Some(i) = at {
                face.entries.remove(i);
            }
            continue;
        }
        let Some((_, binds)) = named.iter().find(|(n, _)| n == name) else {
            if let Some(i) = at {
                face.entries[i].reason += &format!(" (the hand-set target '{name}' is not on this character)");
            }
            continue;
        };
        let runner_up = at.map(|i| format!("{} ({:.2})", face.entries[i].found, face.entries[i].confidence));
        let entry = FaceEntry {
            shape: s.name,
            group: s.group,
            binds: binds.clone(),
            jaw: None,
            expression: None,
            found: describe_binds(name, binds),
            confidence: 1.0,
            reason: "set by hand".into(),
            runner_up,
            derived: false,
        };
        match at {
            Some(i) => face.entries[i] = entry,
            None => {
                // In canonical order.
                let order = |n: &str| FACE_SHAPES.iter().position(|x| x.name == n).unwrap_or(usize::MAX);
                let i = face.entries.iter().position(|e| order(e.shape) > order(s.name)).unwrap_or(face.entries.len());
                face.entries.insert(i, entry);
            }
        }
    }
}

/// Fills the missing shapes from the found ones (step 4 of the module notes).
fn derive(chosen: &mut [Option<Cand>]) {
    let at = |shape: &str| FACE_SHAPES.iter().position(|s| s.name == shape).unwrap_or(0);
    let scaled = |c: &Cand, w: f32| -> (Vec<MorphBind>, Option<f32>) {
        let binds = c.binds.iter().map(|b| MorphBind { weight: b.weight * w, ..*b }).collect();
        (binds, c.jaw.map(|j| j * w))
    };
    let derived = |binds: Vec<MorphBind>, jaw: Option<f32>, found: String, confidence: f32, reason: String| Cand {
        binds,
        jaw,
        expression: None,
        found,
        confidence,
        reason,
        derived: true,
    };
    // Jaw open from the vowel a, else the vowels from jaw open.
    if chosen[at("jawOpen")].is_none() {
        if let Some(aa) = chosen[at("aa")].clone() {
            let (b, j) = scaled(&aa, 1.0);
            chosen[at("jawOpen")] =
                Some(derived(b, j, format!("as aa ({})", aa.found), 0.5, "the vowel a opens the jaw".into()));
        }
    } else if let Some(jaw) = chosen[at("jawOpen")].clone() {
        for (vowel, w) in VOWEL_JAW {
            if chosen[at(vowel)].is_none() {
                let (b, j) = scaled(&jaw, *w);
                let found = format!("{w:.1} × jaw open ({})", jaw.found);
                chosen[at(vowel)] = Some(derived(b, j, found, 0.4, "no mouth shape for it: the jaw opens".into()));
            }
        }
    }
    // Consonants from the vowels that are there.
    for (shape, mix) in FROM_VOWELS {
        if chosen[at(shape)].is_some() {
            continue;
        }
        let parts: Vec<(&str, f32, Cand)> =
            mix.iter().filter_map(|(v, w)| chosen[at(v)].clone().map(|c| (*v, *w, c))).collect();
        if parts.is_empty() {
            continue;
        }
        let mut binds = Vec::new();
        let mut jaw: Option<f32> = None;
        for (_, w, c) in &parts {
            let (b, j) = scaled(c, *w);
            binds.extend(b);
            jaw = match (jaw, j) {
                (Some(a), Some(b)) => Some(a + b),
                (a, b) => a.or(b),
            };
        }
        let found = parts.iter().map(|(v, w, _)| format!("{w:.1} × {v}")).collect::<Vec<_>>().join(" + ");
        chosen[at(shape)] = Some(derived(binds, jaw, found, 0.5, "approximated from the vowels".into()));
    }
    // Both eyes from each eye's blink.
    if chosen[at("blink")].is_none()
        && let (Some(l), Some(r)) = (chosen[at("blinkLeft")].clone(), chosen[at("blinkRight")].clone())
    {
        let binds = l.binds.iter().chain(&r.binds).copied().collect();
        let found = format!("{} + {}", l.found, r.found);
        chosen[at("blink")] = Some(derived(binds, None, found, 0.9, "each eye's blink together".into()));
    }
    // Silence and the closed lips: the rest face, wherever the mouth moves at all.
    let mouth = FACE_SHAPES
        .iter()
        .zip(chosen.iter())
        .any(|(s, c)| c.is_some() && matches!(s.group, FaceGroup::Viseme | FaceGroup::Jaw));
    if mouth {
        for (shape, confidence, why) in
            [("sil", 0.9, "silence is the rest face"), ("PP", 0.6, "lips closed: the rest face")]
        {
            if chosen[at(shape)].is_none() {
                chosen[at(shape)] = Some(derived(Vec::new(), None, "the rest face".into(), confidence, why.into()));
            }
        }
    }
}

fn summary(src: &FaceSources, entries: &[FaceEntry]) -> String {
    if entries.is_empty() {
        return if src.is_empty() {
            "no face: no morph targets, VRM expressions or jaw joint".into()
        } else {
            format!(
                "no face: {} morph targets and {} VRM expressions, none named as a face shape",
                src.targets.len(),
                src.expressions.len()
            )
        };
    }
    let found = entries.iter().filter(|e| !e.derived).count();
    let derived = entries.len() - found;
    let visemes = entries.iter().filter(|e| e.group == FaceGroup::Viseme).count();
    format!("{found} shapes found, {derived} approximated; {visemes} of 15 visemes")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::sources::{Expression, MorphTarget};

    fn targets(names: &[&str]) -> Vec<MorphTarget> {
        names
            .iter()
            .enumerate()
            .map(|(i, n)| MorphTarget { mesh: 0, mesh_name: "Head".into(), index: i, name: Some((*n).into()) })
            .collect()
    }

    #[test]
    fn oculus_and_arkit_names_are_recognised() {
        let src = FaceSources {
            targets: targets(&[
                "viseme_sil",
                "viseme_aa",
                "viseme_PP",
                "eyeBlinkLeft",
                "eyeBlinkRight",
                "jawOpen",
                "eyeLookUpLeft",
                "eyeLookUpRight",
                "browInnerUp",
            ]),
            ..Default::default()
        };
        let m = auto_face_map(&src);
        let e = |s: &str| m.get(s).unwrap_or_else(|| panic!("{s} missing: {m:#?}"));
        assert_eq!(e("aa").binds, vec![MorphBind { mesh: 0, target: 1, weight: 1.0 }]);
        assert!(!e("aa").derived && !e("PP").derived && !e("sil").derived);
        assert_eq!(e("blinkLeft").binds[0].target, 3);
        assert_eq!(e("blink").binds.len(), 2, "both ARKit blinks");
        assert_eq!(e("lookUp").binds.len(), 2);
        assert_eq!(e("jawOpen").binds[0].target, 5);
        assert!(e("E").derived, "E from the jaw");
        assert!(m.get("happy").is_none() && m.get("lookLeft").is_none());
    }

    #[test]
    fn vrm_presets_win_over_names_and_the_name_is_the_runner_up() {
        let src = FaceSources {
            targets: targets(&["ah", "blink_left"]),
            expressions: vec![Expression {
                name: "A".into(),
                preset: Some("aa".into()),
                source: "VRM 0.x",
                binds: vec![MorphBind { mesh: 0, target: 0, weight: 1.0 }],
                material_binds: false,
            }],
            ..Default::default()
        };
        let m = auto_face_map(&src);
        let aa = m.get("aa").unwrap();
        assert_eq!((aa.confidence, aa.expression.as_deref()), (1.0, Some("A")));
        assert_eq!(aa.runner_up.as_deref(), Some("morph 'ah' (0.85)"));
        assert_eq!(m.get("blinkLeft").unwrap().binds[0].target, 1);
        assert!(m.get("blink").is_none(), "one eye's blink is not both");
        assert!(m.get("SS").is_none(), "no i to make s from");
        assert!(m.get("TH").unwrap().derived);
    }

    #[test]
    fn a_jaw_alone_drives_the_mouth_and_nothing_says_no_face() {
        let src = FaceSources { jaw: Some(3), jaw_name: Some("Jaw".into()), ..Default::default() };
        let m = auto_face_map(&src);
        assert_eq!(m.get("jawOpen").unwrap().jaw, Some(1.0));
        assert_eq!(m.get("O").unwrap().jaw, Some(0.6));
        assert!(m.get("O").unwrap().derived);
        assert!(m.get("blink").is_none());
        let none = auto_face_map(&FaceSources::default());
        assert!(none.is_empty());
        assert!(none.summary.starts_with("no face"), "{}", none.summary);
        let unnamed = FaceSources { targets: targets(&["flyA_000", "flyA_001"]), ..Default::default() };
        assert!(auto_face_map(&unnamed).is_empty());
    }

    #[test]
    fn vroid_and_vrchat_names() {
        let src = FaceSources {
            targets: targets(&[
                "Fcl_MTH_A",
                "Fcl_EYE_Close_L",
                "Fcl_EYE_Close_R",
                "Fcl_ALL_Joy",
                "vrc.v_ss",
                "Fcl_MTH_I",
            ]),
            ..Default::default()
        };
        let m = auto_face_map(&src);
        assert_eq!(m.get("aa").unwrap().binds[0].target, 0);
        assert_eq!(m.get("blinkRight").unwrap().binds[0].target, 2);
        assert_eq!(m.get("happy").unwrap().binds[0].target, 3);
        assert_eq!(m.get("SS").unwrap().binds[0].target, 4);
        assert!(!m.get("SS").unwrap().derived);
        assert_eq!(m.get("blink").unwrap().binds.len(), 2);
    }

    #[test]
    fn hand_set_entries_go_over_the_automatic_ones() {
        let src = FaceSources { targets: targets(&["Angry", "Surprised", "Sad"]), ..Default::default() };
        let mut face = auto_face_map(&src);
        assert!(face.get("sad").is_some() && face.get("happy").is_none());
        let overrides: std::collections::BTreeMap<String, String> = [
            ("happy".to_string(), "Surprised".to_string()),
            ("sad".to_string(), String::new()),
            ("angry".to_string(), "NoSuchTarget".to_string()),
        ]
        .into_iter()
        .collect();
        apply_overrides(&mut face, &src, &overrides);
        let happy = face.get("happy").expect("set by hand");
        assert_eq!((happy.reason.as_str(), happy.confidence, happy.binds.len()), ("set by hand", 1.0, 1));
        assert_eq!(face.get("sad"), None, "none, by hand");
        assert!(face.get("angry").is_some_and(|e| e.reason.contains("not on this character")));
        // Still in canonical order.
        let order: Vec<usize> =
            face.entries.iter().map(|e| FACE_SHAPES.iter().position(|s| s.name == e.shape).unwrap_or(0)).collect();
        assert!(order.windows(2).all(|w| w[0] < w[1]), "{order:?}");
    }
}
