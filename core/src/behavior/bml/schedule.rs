//! Scheduling: every behavior's sync points resolved to seconds, from its natural length, its
//! constraints and the behaviors it refers to.

use super::{Behavior, BmlError, Kind, Script, Sync, Timed};

/// Where the sync points fall within a behavior of `d` seconds (fractions of d, or fixed
/// blend times for gaze and reach).
fn template(kind: &Kind, d: f32) -> [f32; 5] {
    match kind {
        Kind::Gaze { .. } => {
            let r = 0.5f32.min(d * 0.5);
            [0.0, r, r, (d - 0.3).max(r), d]
        }
        Kind::Reach { .. } => {
            let b = (d * 0.27).min(0.6);
            [0.0, b, b, d - b, d]
        }
        Kind::Head { .. } => [0.0, 0.2 * d, 0.25 * d, 0.8 * d, d],
        Kind::Face { attack, release, .. } => {
            let (a, r) = (attack.min(d * 0.5), release.min(d * 0.5));
            [0.0, a, a, d - r, d]
        }
        Kind::Animation { .. } | Kind::Locomotion { .. } | Kind::Speech { .. } => [0.0, 0.1 * d, 0.5 * d, 0.9 * d, d],
    }
}

/// Natural length of a behavior in seconds (before `start`/`end` constraints stretch it):
/// gaze 2 s (held), head 0.6 s per swing, reach 2.2 s; `length` gives animations (the clip),
/// locomotion (distance over speed) and speech (the synthesised audio), or `None` when it
/// cannot (an unknown clip).
fn natural(kind: &Kind, length: &dyn Fn(&Kind) -> Option<f32>) -> Option<f32> {
    match kind {
        Kind::Gaze { .. } => Some(2.0),
        Kind::Head { repeats, .. } => Some(0.6 * repeats),
        Kind::Reach { .. } => Some(2.2),
        Kind::Face { attack, release, .. } => Some((attack + release + 1.0).max(0.2)),
        _ => length(kind),
    }
}

/// Resolves every sync point to seconds. `length` gives the length of animations (their clip)
/// and locomotion (their walk), `None` if it has none (an unknown clip name).
///
/// # Errors
/// An unknown clip, more than start and end (or one other point) constrained, an end before
/// its start, or references that go round in a circle — at the behavior's line and column.
pub fn schedule(script: &Script, length: &dyn Fn(&Kind) -> Option<f32>) -> Result<Vec<Timed>, BmlError> {
    schedule_with(script, length, &|_, _| None)
}

/// [`schedule`] for scripts with speech: `word_start` gives the time at which a speech says its
/// text at a character position (where a mark's word starts), from the speech's start, as its
/// synthesiser said it, for references to its marks.
///
/// # Errors
/// As [`schedule`]; and a mark whose word has no time.
pub fn schedule_with(
    script: &Script,
    length: &dyn Fn(&Kind) -> Option<f32>,
    word_start: &dyn Fn(&Kind, usize) -> Option<f32>,
) -> Result<Vec<Timed>, BmlError> {
    let n = script.behaviors.len();
    let mut times: Vec<Option<[f32; 5]>> = vec![None; n];
    let err = |b: &Behavior, message: String| BmlError { line: b.line, column: b.column, message };
    let index = |id: &str| script.behaviors.iter().position(|b| b.id == id);
    let mut progress = true;
    while progress {
        progress = false;
        for (i, b) in script.behaviors.iter().enumerate() {
            if times[i].is_some() {
                continue;
            }
            // Resolve this behavior's constraints, if what they refer to is known.
            let mut fixed: Vec<(usize, f32)> = Vec::new();
            let mut waiting = false;
            for (k, s) in b.sync.iter().enumerate() {
                match s {
                    None => {}
                    Some(Sync::At(t)) => fixed.push((k, *t)),
                    Some(Sync::Ref { id, point, offset }) => match index(id).and_then(|j| times[j]) {
                        Some(t) => fixed.push((k, t[*point] + offset)),
                        None => waiting = true,
                    },
                    Some(Sync::Mark { id, mark, offset }) => {
                        let Some(j) = index(id) else { continue };
                        let Some(t) = times[j] else {
                            waiting = true;
                            continue;
                        };
                        let speech = &script.behaviors[j].kind;
                        let word = match speech {
                            Kind::Speech { marks, .. } => marks.iter().find(|(m, _)| m == mark).map(|(_, w)| *w),
                            _ => None,
                        };
                        let at = word.and_then(|w| word_start(speech, w)).ok_or_else(|| {
                            err(
                                b,
                                format!("{:?}: the time of {id}:{mark} is not known (no word follows the mark?)", b.id),
                            )
                        })?;
                        fixed.push((k, t[0] + at + offset));
                    }
                }
            }
            if waiting {
                continue;
            }
            let d = natural(&b.kind, length).ok_or_else(|| match &b.kind {
                Kind::Animation { name } => {
                    err(b, format!("<animation id={:?}>: the behavior set has no clip {name:?}", b.id))
                }
                Kind::Speech { .. } => err(b, format!("<speech id={:?}>: it was not synthesised", b.id)),
                _ => err(b, format!("{:?}: its length is not known", b.id)),
            })?;
            let t = match fixed.as_slice() {
                [] => shift(template(&b.kind, d), 0.0),
                [(k, t)] => shift(template(&b.kind, d), t - template(&b.kind, d)[*k]),
                [(0, s), (4, e)] => {
                    if e <= s {
                        return Err(err(b, format!("{:?} ends ({e:.2} s) before it starts ({s:.2} s)", b.id)));
                    }
                    shift(template(&b.kind, e - s), *s)
                }
                _ => {
                    return Err(err(
                        b,
                        format!("{:?}: set start and end, or one sync point, not {}", b.id, fixed.len()),
                    ));
                }
            };
            if t[0] < -1e-4 {
                return Err(err(b, format!("{:?} would start {:.2} s before the script does", b.id, -t[0])));
            }
            times[i] = Some(t);
            progress = true;
        }
    }
    if let Some(i) = times.iter().position(Option::is_none) {
        let b = &script.behaviors[i];
        return Err(err(b, format!("{:?} waits on behaviors that wait on it (a circle of references)", b.id)));
    }
    Ok(script
        .behaviors
        .iter()
        .zip(times)
        .map(|(b, t)| Timed {
            id: b.id.clone(),
            kind: b.kind.clone(),
            times: t.unwrap_or([0.0; 5]),
            line: b.line,
            column: b.column,
        })
        .collect())
}

/// Sync point times moved by `by` seconds.
fn shift(t: [f32; 5], by: f32) -> [f32; 5] {
    t.map(|x| x + by)
}
