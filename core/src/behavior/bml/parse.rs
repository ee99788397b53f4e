//! Reading a BML script: the root, each behavior element's tag, attributes and values, its
//! sync constraints, and references checked against the script's ids; errors at their line and
//! column.

use glam::Vec3;

use super::{Behavior, BmlError, Kind, MAX_SCRIPT_BYTES, SYNC_POINTS, Script, Sync, Target};
use crate::behavior::controllers::{GazeRange, HeadKind};

/// Parses a script.
///
/// # Errors
/// Malformed XML, an unknown element or attribute, a bad value, a duplicate id, or a reference
/// to an id that does not exist — each with its line and column.
pub fn parse(text: &str) -> Result<Script, BmlError> {
    if text.len() > MAX_SCRIPT_BYTES {
        return Err(BmlError { line: 1, column: 1, message: format!("the script is over {MAX_SCRIPT_BYTES} bytes") });
    }
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        let p = e.pos();
        BmlError { line: p.row, column: p.col, message: e.to_string() }
    })?;
    let root = doc.root_element();
    check_root(&doc, root)?;
    let mut behaviors: Vec<Behavior> = Vec::new();
    for n in root.children().filter(roxmltree::Node::is_element) {
        let b = parse_behavior(&doc, n, &behaviors)?;
        behaviors.push(b);
    }
    check_references(&behaviors)?;
    Ok(Script { id: root.attribute("id").unwrap_or("bml").to_string(), behaviors })
}

/// An error at the start of a node.
fn at(doc: &roxmltree::Document, n: roxmltree::Node, message: String) -> BmlError {
    let p = doc.text_pos_at(n.range().start);
    BmlError { line: p.row, column: p.col, message }
}

/// The root is one `<bml>` element with only the attributes BML gives it.
fn check_root(doc: &roxmltree::Document, root: roxmltree::Node) -> Result<(), BmlError> {
    if root.tag_name().name() != "bml" {
        return Err(at(
            doc,
            root,
            format!("the root element is <{}>; a script is one <bml> element", root.tag_name().name()),
        ));
    }
    for a in root.attributes() {
        if !matches!(a.name(), "id" | "characterId" | "composition") {
            return Err(at(doc, root, format!("<bml> has no attribute {:?}", a.name())));
        }
    }
    Ok(())
}

/// One behavior element: its tag and attributes checked, its id new among `behaviors` (those
/// before it), its kind and sync points parsed.
fn parse_behavior<'a, 'input>(
    doc: &'a roxmltree::Document<'input>,
    n: roxmltree::Node<'a, 'input>,
    behaviors: &[Behavior],
) -> Result<Behavior, BmlError> {
    let tag = n.tag_name().name();
    let allowed: &[&str] = match tag {
        "gaze" => &["target", "influence", "speed"],
        "head" => &["lexeme", "repeats", "amount"],
        "animation" => &["name"],
        "reach" | "pointing" => &["target", "hand", "mode"],
        "locomotion" => &["target", "speed"],
        "gesture" => &["lexeme", "name"],
        "faceLexeme" | "face" => &["lexeme", "amount", "attack", "release"],
        "speech" => &[],
        other => {
            return Err(at(
                doc,
                n,
                format!(
                    "unknown behavior <{other}> (known: gaze, head, animation, gesture, reach, pointing, locomotion, speech, faceLexeme)"
                ),
            ));
        }
    };
    for a in n.attributes() {
        let name = a.name();
        if name != "id" && !SYNC_POINTS.contains(&name) && !allowed.contains(&name) {
            return Err(at(doc, n, format!("<{tag}> has no attribute {name:?}")));
        }
    }
    let id = n.attribute("id").ok_or_else(|| at(doc, n, format!("<{tag}> needs an id")))?.to_string();
    if behaviors.iter().any(|b| b.id == id) {
        return Err(at(doc, n, format!("the id {id:?} is used twice")));
    }
    let el = Element { doc, n, tag, id };
    let kind = el.kind()?;
    let sync = el.sync()?;
    let p = doc.text_pos_at(n.range().start);
    Ok(Behavior { id: el.id, kind, sync, line: p.row, column: p.col })
}

/// A behavior element being parsed: its node, tag and id, for values and their errors.
struct Element<'a, 'input> {
    doc: &'a roxmltree::Document<'input>,
    n: roxmltree::Node<'a, 'input>,
    tag: &'input str,
    id: String,
}

impl<'a> Element<'a, '_> {
    /// An error at this element.
    fn error(&self, message: String) -> BmlError {
        at(self.doc, self.n, message)
    }

    /// A required attribute.
    fn need(&self, name: &str) -> Result<&'a str, BmlError> {
        let (tag, id) = (self.tag, &self.id);
        self.n.attribute(name).ok_or_else(|| self.error(format!("<{tag} id={id:?}> needs {name}")))
    }

    /// A number attribute within `range`, `default` when absent.
    fn number(&self, name: &str, default: f32, range: std::ops::RangeInclusive<f32>) -> Result<f32, BmlError> {
        let (tag, id) = (self.tag, &self.id);
        match self.n.attribute(name) {
            None => Ok(default),
            Some(v) => match v.trim().parse::<f32>() {
                Ok(x) if x.is_finite() && range.contains(&x) => Ok(x),
                _ => Err(self.error(format!(
                    "{name}={v:?} on <{tag} id={id:?}> is not a number in {}..={}",
                    range.start(),
                    range.end()
                ))),
            },
        }
    }

    /// A target: `x y z` or an object name.
    fn target(&self, t: &str) -> Result<Target, BmlError> {
        let (tag, id) = (self.tag, &self.id);
        let parts: Vec<&str> = t.split_whitespace().collect();
        if parts.len() == 3 {
            let v: Vec<f32> = parts.iter().filter_map(|p| p.parse::<f32>().ok()).filter(|x| x.is_finite()).collect();
            if v.len() == 3 {
                return Ok(Target::Point(Vec3::new(v[0], v[1], v[2])));
            }
            return Err(self.error(format!("target {t:?} on <{tag} id={id:?}> is not three numbers")));
        }
        if parts.len() == 1 {
            return Ok(Target::Object(parts[0].to_string()));
        }
        Err(self.error(format!("target {t:?} on <{tag} id={id:?}> is neither \"x y z\" nor an object name")))
    }

    /// A hand: LEFT or RIGHT (0 or 1), `None` when absent.
    fn hand(&self, v: Option<&str>) -> Result<Option<usize>, BmlError> {
        let (tag, id) = (self.tag, &self.id);
        match v.map(str::to_ascii_uppercase).as_deref() {
            None => Ok(None),
            Some("LEFT" | "LEFT_HAND") => Ok(Some(0)),
            Some("RIGHT" | "RIGHT_HAND") => Ok(Some(1)),
            Some(other) => Err(self.error(format!("hand {other:?} on <{tag} id={id:?}> is not LEFT or RIGHT"))),
        }
    }

    /// What the behavior does, from its tag and attributes.
    fn kind(&self) -> Result<Kind, BmlError> {
        let n = self.n;
        Ok(match self.tag {
            "gaze" => self.gaze()?,
            "head" => self.head()?,
            "animation" => Kind::Animation { name: self.need("name")?.to_string() },
            "gesture" => match (n.attribute("name"), n.attribute("lexeme")) {
                (Some(name), _) => Kind::Animation { name: name.to_string() },
                (None, Some(lexeme)) => Kind::Animation { name: lexeme.to_ascii_lowercase() },
                (None, None) => return Err(self.error(format!("<gesture id={:?}> needs lexeme or name", self.id))),
            },
            "speech" => self.speech()?,
            "faceLexeme" | "face" => self.face()?,
            "reach" | "pointing" => Kind::Reach {
                target: self.target(self.need("target")?)?,
                hand: self.hand(n.attribute("hand").or(n.attribute("mode")))?,
                pointing: self.tag == "pointing",
            },
            _ => Kind::Locomotion {
                target: self.target(self.need("target")?)?,
                speed: self.number("speed", 1.3, 0.3..=4.0)?,
            },
        })
    }

    /// A `faceLexeme`: its shape, amount, attack and release.
    fn face(&self) -> Result<Kind, BmlError> {
        let id = &self.id;
        let lexeme = self.need("lexeme")?;
        let shape = match lexeme.to_ascii_uppercase().as_str() {
            "SMILE" | "HAPPY" | "JOY" => Some("happy"),
            "FROWN" | "ANGRY" | "ANGER" => Some("angry"),
            "SAD" | "SORROW" => Some("sad"),
            "RELAXED" | "CALM" | "CONTENT" => Some("relaxed"),
            "SURPRISED" | "SURPRISE" | "RAISE_BROWS" | "SHOCK" => Some("surprised"),
            "BLINK" => Some("blink"),
            "WINK_LEFT" => Some("blinkLeft"),
            "WINK_RIGHT" => Some("blinkRight"),
            _ => crate::face::FACE_SHAPES.iter().find(|s| s.name.eq_ignore_ascii_case(lexeme)).map(|s| s.name),
        };
        let Some(shape) = shape else {
            return Err(self.error(format!(
                "lexeme {lexeme:?} on <faceLexeme id={id:?}> is no face expression (SMILE, FROWN, SAD, RELAXED, SURPRISED, RAISE_BROWS, BLINK, WINK_LEFT, WINK_RIGHT, or a face shape such as aa or happy)"
            )));
        };
        Ok(Kind::Face {
            shape,
            amount: self.number("amount", 1.0, 0.0..=1.0)?,
            attack: self.number("attack", 0.3, 0.0..=5.0)?,
            release: self.number("release", 0.3, 0.0..=5.0)?,
        })
    }

    /// A `speech`: its `<text>`, with the `<sync id>` marks in it placed before the next word.
    fn speech(&self) -> Result<Kind, BmlError> {
        let id = &self.id;
        let mut texts = self.n.children().filter(roxmltree::Node::is_element);
        let Some(t) = texts.next().filter(|t| t.tag_name().name() == "text") else {
            return Err(self.error(format!("<speech id={id:?}> needs one <text> element")));
        };
        if texts.next().is_some() {
            return Err(self.error(format!("<speech id={id:?}> has more than its <text>")));
        }
        let mut text = String::new();
        let mut marks: Vec<(String, usize)> = Vec::new();
        for c in t.children() {
            if c.is_text() {
                text.push_str(c.text().unwrap_or_default());
            } else if c.is_element() {
                let mark = c.attribute("id").filter(|_| c.tag_name().name() == "sync");
                let Some(mark) = mark else {
                    let tag = c.tag_name().name();
                    return Err(at(
                        self.doc,
                        c,
                        format!("<text> of {id:?} holds <{tag}>; only <sync id=\"…\"/> marks"),
                    ));
                };
                if marks.iter().any(|(m, _)| m == mark) || SYNC_POINTS.contains(&mark) {
                    return Err(at(
                        self.doc,
                        c,
                        format!("the mark {mark:?} of {id:?} is used twice or is a sync point's name"),
                    ));
                }
                marks.push((mark.to_string(), text.split_whitespace().count()));
                text.push(' ');
            }
        }
        let words: Vec<&str> = text.split_whitespace().collect();
        let text = words.join(" ");
        if text.is_empty() {
            return Err(self.error(format!("<speech id={id:?}> has no text to say")));
        }
        // Word counts to character positions in the text as it is said.
        let marks = marks
            .into_iter()
            .map(|(m, n)| {
                let at = if n == 0 { 0 } else { words[..n.min(words.len())].join(" ").chars().count() + 1 };
                (m, at.min(text.chars().count()))
            })
            .collect();
        Ok(Kind::Speech { text, marks })
    }

    /// A `gaze`: its influence, target and speed.
    fn gaze(&self) -> Result<Kind, BmlError> {
        let id = &self.id;
        let range = match self.n.attribute("influence").map(str::to_ascii_uppercase).as_deref() {
            None | Some("NECK") => GazeRange::Neck,
            Some("EYES") => GazeRange::Eyes,
            Some("HEAD") => GazeRange::Head,
            Some("CHEST" | "SHOULDER") => GazeRange::Chest,
            Some("SPINE" | "WAIST" | "WHOLE") => GazeRange::Spine,
            Some(other) => {
                return Err(self.error(format!(
                    "influence {other:?} on <gaze id={id:?}> is not EYES, HEAD, NECK, CHEST or SPINE"
                )));
            }
        };
        Ok(Kind::Gaze {
            target: self.target(self.need("target")?)?,
            range,
            speed: self.number("speed", 1.0, 0.1..=5.0)?,
        })
    }

    /// A `head` movement: its lexeme, repeats and amount.
    fn head(&self) -> Result<Kind, BmlError> {
        let id = &self.id;
        let kind = match self.need("lexeme")?.to_ascii_uppercase().as_str() {
            "NOD" => HeadKind::Nod,
            "SHAKE" => HeadKind::Shake,
            "TILT" => HeadKind::Tilt,
            other => {
                return Err(self.error(format!("lexeme {other:?} on <head id={id:?}> is not NOD, SHAKE or TILT")));
            }
        };
        Ok(Kind::Head {
            kind,
            repeats: self.number("repeats", 1.0, 0.5..=10.0)?,
            amount_deg: self.number("amount", 0.5, 0.0..=1.0)? * 30.0,
        })
    }

    /// The constraints on its sync points.
    fn sync(&self) -> Result<[Option<Sync>; 5], BmlError> {
        let (tag, id) = (self.tag, &self.id);
        let mut sync: [Option<Sync>; 5] = Default::default();
        for (k, point) in SYNC_POINTS.iter().enumerate() {
            let Some(v) = self.n.attribute(*point) else { continue };
            sync[k] = Some(parse_sync(v).ok_or_else(|| {
                self.error(format!(
                    "{point}={v:?} on <{tag} id={id:?}> is neither seconds nor \"id:syncpoint[+/-seconds]\""
                ))
            })?);
        }
        Ok(sync)
    }
}

/// References must name behaviors of the script.
fn check_references(behaviors: &[Behavior]) -> Result<(), BmlError> {
    for b in behaviors {
        let error = |message: String| BmlError { line: b.line, column: b.column, message };
        for (k, s) in b.sync.iter().enumerate() {
            let Some(s) = s else { continue };
            let point = SYNC_POINTS[k];
            match s {
                Sync::Ref { id, .. } if !behaviors.iter().any(|x| &x.id == id) => {
                    return Err(error(format!("{:?} refers to {id:?}, which is not a behavior of this script", b.id)));
                }
                Sync::Mark { id, mark, .. } => match behaviors.iter().find(|x| &x.id == id).map(|x| &x.kind) {
                    None => {
                        return Err(error(format!(
                            "{:?} refers to {id:?}, which is not a behavior of this script",
                            b.id
                        )));
                    }
                    Some(Kind::Speech { marks, .. }) if marks.iter().any(|(m, _)| m == mark) => {}
                    Some(Kind::Speech { .. }) => {
                        return Err(error(format!(
                            "{point}=\"{id}:{mark}\" on {:?}: the speech {id:?} has no mark {mark:?}",
                            b.id
                        )));
                    }
                    Some(_) => {
                        return Err(error(format!(
                            "{point}=\"{id}:{mark}\" on {:?}: {mark:?} is not a sync point (start, ready, stroke, relax, end) and {id:?} is no speech",
                            b.id
                        )));
                    }
                },
                _ => {}
            }
        }
    }
    Ok(())
}

/// `1.5`, `g1:ready`, `h1:end+0.2`, `a1:start - 0.5`, `s1:w2` (a speech's mark).
fn parse_sync(v: &str) -> Option<Sync> {
    let v = v.trim();
    if let Ok(t) = v.parse::<f32>() {
        return (t.is_finite() && t >= 0.0).then_some(Sync::At(t));
    }
    let (id, rest) = v.split_once(':')?;
    let split = rest.find(['+', '-']);
    let (point, offset) = match split {
        Some(i) => {
            let off: f32 = rest[i..].replace(' ', "").parse().ok()?;
            (rest[..i].trim(), off)
        }
        None => (rest.trim(), 0.0),
    };
    let (id, ok) = (id.trim().to_string(), !id.trim().is_empty() && offset.is_finite());
    match SYNC_POINTS.iter().position(|p| *p == point) {
        Some(point) => ok.then_some(Sync::Ref { id, point, offset }),
        // A speech's mark: a name.
        None => (ok && !point.is_empty() && point.chars().all(|c| c.is_alphanumeric() || c == '_' || c == '.'))
            .then(|| Sync::Mark { id, mark: point.to_string(), offset }),
    }
}
