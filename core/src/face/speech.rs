//! Speech to a face: phonemes with their times (as a synthesiser reports them) to curves of the
//! canonical visemes, with coarticulation, and blinks at natural intervals.
//!
//! Coarticulation follows Cohen and Massaro's dominance model: every phoneme's viseme has a
//! dominance that peaks at the phoneme's target time (its start, or a little after for a long
//! phoneme: the mouth leads the sound) and falls off exponentially either side, over a time that
//! grows with the phoneme's length. At every moment a viseme's weight is its share of the summed
//! dominance, so neighbouring shapes blend, a short consonant between two vowels barely closes
//! the mouth, a pause brings it to rest, and no shape snaps on or off within a frame.
//!
//! Phoneme names are espeak-ng's mnemonics (`h@l'oU`, `D'e@`): stress marks are dropped and the
//! rest is read as the sound it names. [`viseme_of`] is the table.

/// One phoneme of an utterance, seconds from its start.
#[derive(Clone, Debug, PartialEq)]
pub struct Phone {
    /// The synthesiser's name for it (espeak-ng's mnemonic: `aI`, `D`, `_:` for a pause).
    pub symbol: String,
    /// Start, seconds.
    pub start: f32,
    /// End (the next phoneme's start), seconds.
    pub end: f32,
}

/// One word of an utterance.
#[derive(Clone, Debug, PartialEq)]
pub struct Word {
    /// The word as written.
    pub text: String,
    /// Where it starts in the text, in characters.
    pub at: usize,
    /// Start, seconds.
    pub start: f32,
    /// End, seconds.
    pub end: f32,
}

/// What a synthesiser said: its phonemes and words with their times.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Utterance {
    /// Phonemes in order, each ending where the next starts.
    pub phones: Vec<Phone>,
    /// Words in order.
    pub words: Vec<Word>,
    /// Length of the audio, seconds.
    pub duration: f32,
}

impl Utterance {
    /// An utterance from phoneme start times (seconds, in order) and the audio's length: each
    /// phoneme ends where the next starts, the last at the end of the audio.
    #[must_use]
    pub fn from_starts(starts: &[(String, f32)], words: Vec<Word>, duration: f32) -> Self {
        let phones = starts
            .iter()
            .enumerate()
            .map(|(i, (symbol, start))| {
                let end = starts.get(i + 1).map_or(duration, |n| n.1).max(*start);
                Phone { symbol: symbol.clone(), start: *start, end }
            })
            .collect();
        Self { phones, words, duration }
    }
}

impl Utterance {
    /// When the text at character `pos` is said: the start of the word that starts there, else
    /// between the words before and after it in proportion to the characters (a synthesiser may
    /// say two short words as one); `None` without words.
    #[must_use]
    pub fn time_at_char(&self, pos: usize) -> Option<f32> {
        let before = self.words.iter().filter(|w| w.at <= pos).max_by_key(|w| w.at);
        let after = self.words.iter().filter(|w| w.at > pos).min_by_key(|w| w.at);
        match (before, after) {
            (Some(b), _) if b.at == pos => Some(b.start),
            (Some(b), Some(a)) => Some(b.start + (a.start - b.start) * (pos - b.at) as f32 / (a.at - b.at) as f32),
            (Some(b), None) => Some(b.end.max(b.start)),
            (None, Some(a)) => Some(a.start),
            (None, None) => None,
        }
    }
}

/// Utterances placed one after another on one timeline: each part's phonemes and words moved
/// by its start (seconds), a pause filling the time between parts, over `duration` seconds.
#[must_use]
pub fn merge(parts: &[(f32, &Utterance)], duration: f32) -> Utterance {
    let mut order: Vec<&(f32, &Utterance)> = parts.iter().collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = Utterance { duration, ..Utterance::default() };
    for (at, u) in order {
        let last = out.phones.last().map_or(0.0, |p| p.end);
        if *at > last {
            out.phones.push(Phone { symbol: "_".into(), start: last, end: *at });
        }
        out.phones.extend(u.phones.iter().map(|p| Phone {
            symbol: p.symbol.clone(),
            start: p.start + at,
            end: p.end + at,
        }));
        out.words.extend(u.words.iter().map(|w| Word { start: w.start + at, end: w.end + at, ..w.clone() }));
    }
    out
}

/// The canonical viseme of a phoneme (`sil` for a pause), or `None` for a sound with no mouth
/// shape of its own (h, a glottal stop): the neighbouring shapes cover it.
#[must_use]
pub fn viseme_of(symbol: &str) -> Option<&'static str> {
    let s = symbol.trim_matches(|c: char| matches!(c, '\'' | ',' | '%' | '=' | '#' | ':' | '-'));
    if symbol.starts_with('_') || s.is_empty() {
        return Some("sil");
    }
    Some(match s {
        "p" | "b" | "m" => "PP",
        "f" | "v" => "FF",
        "T" | "D" => "TH",
        "t" | "d" | "t2" | "d2" | "t#" => "DD",
        "k" | "g" | "N" | "x" | "c" => "kk",
        "tS" | "dZ" | "S" | "Z" | "S;" => "CH",
        "s" | "z" => "SS",
        "n" | "l" | "L" | "l/" | "n2" | "l2" => "nn",
        "r" | "R" | "r/" | "*" => "RR",
        "w" => "U",
        "j" => "I",
        "h" | "?" => return None,
        _ => match s.chars().next()? {
            'a' | 'A' | 'V' | '&' => "aa",
            '@' | '3' | 'e' | 'E' => "E",
            'i' | 'I' | 'y' | 'Y' => "I",
            'o' | 'O' | '0' => "O",
            'u' | 'U' => "U",
            _ => return None,
        },
    })
}

/// Whether a viseme is a vowel's.
#[must_use]
pub fn is_vowel(viseme: &str) -> bool {
    matches!(viseme, "aa" | "E" | "I" | "O" | "U")
}

/// Curves of canonical face shapes, sampled at a fixed rate from time 0.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaceCurves {
    /// Samples per second.
    pub fps: f32,
    /// Number of samples of every curve.
    pub frames: usize,
    /// `(canonical shape, weight per sample)`; `sil` is the rest face and has no curve.
    pub curves: Vec<(&'static str, Vec<f32>)>,
}

impl FaceCurves {
    /// The curve of a shape.
    #[must_use]
    pub fn get(&self, shape: &str) -> Option<&[f32]> {
        self.curves.iter().find(|(s, _)| *s == shape).map(|(_, c)| c.as_slice())
    }

    /// The time of sample `f`, seconds.
    #[must_use]
    pub fn time(&self, f: usize) -> f32 {
        f as f32 / self.fps
    }
}

/// How strongly a viseme holds the mouth against its neighbours, and over how long.
fn dominance(viseme: &str, dur: f32) -> (f32, f32) {
    // (strength, fall-off time constant in seconds)
    let tau = (dur * 0.5).clamp(0.025, 0.09);
    match viseme {
        // Lips that must close or touch the teeth win over their neighbours.
        "PP" | "FF" => (1.6, tau),
        "sil" => (1.0, (dur * 0.5).clamp(0.03, 0.15)),
        v if is_vowel(v) => (1.0, tau),
        _ => (0.6, tau * 0.8),
    }
}

/// The viseme curves of an utterance at `fps` samples per second (coarticulated, see the module
/// notes), over the utterance's duration and a short rest after it.
#[must_use]
pub fn viseme_curves(u: &Utterance, fps: f32) -> FaceCurves {
    let fps = fps.max(1.0);
    let end = u.duration.max(u.phones.last().map_or(0.0, |p| p.end)) + 0.2;
    viseme_curves_over(u, fps, (end * fps).ceil() as usize + 1)
}

/// [`viseme_curves`] over exactly `frames` samples (to play with a performance of that length).
#[must_use]
pub fn viseme_curves_over(u: &Utterance, fps: f32, frames: usize) -> FaceCurves {
    let fps = fps.max(1.0);
    let end = (frames.saturating_sub(1) as f32 / fps).max(u.phones.last().map_or(0.0, |p| p.end) + 0.2);
    // (viseme, target time, strength, time constant)
    let mut targets: Vec<(&'static str, f32, f32, f32)> = Vec::with_capacity(u.phones.len() + 2);
    targets.push(("sil", -0.2, 1.0, 0.1));
    for p in &u.phones {
        let Some(v) = viseme_of(&p.symbol) else { continue };
        let dur = (p.end - p.start).max(0.0);
        // The mouth reaches a shape as its sound starts, a little later for a long sound.
        let at = p.start + (dur * 0.3).min(0.03);
        let (a, tau) = dominance(v, dur);
        targets.push((v, at, a, tau));
    }
    targets.push(("sil", end, 1.0, 0.1));
    let names: Vec<&'static str> =
        super::FACE_SHAPES.iter().filter(|s| s.group == super::FaceGroup::Viseme).map(|s| s.name).collect();
    let mut curves: Vec<(&'static str, Vec<f32>)> =
        names.iter().filter(|n| **n != "sil").map(|n| (*n, vec![0.0; frames])).collect();
    let mut first = 0;
    for f in 0..frames {
        let t = f as f32 / fps;
        // Only targets within reach matter (dominance beyond ten time constants is nil).
        while first < targets.len() && targets[first].1 + 1.5 < t {
            first += 1;
        }
        let mut total = 0.0f32;
        let mut each = [0.0f32; 15];
        for &(v, at, a, tau) in targets[first..].iter().take_while(|x| x.1 - 1.5 < t) {
            let d = a * (-(t - at).abs() / tau).exp();
            total += d;
            if let Some(i) = names.iter().position(|n| *n == v) {
                each[i] += d;
            }
        }
        if total <= 0.0 {
            continue;
        }
        for (i, n) in names.iter().enumerate() {
            if let Some((_, c)) = curves.iter_mut().find(|(s, _)| s == n) {
                c[f] = each[i] / total;
            }
        }
    }
    FaceCurves { fps, frames, curves }
}

/// Where the head nods as it speaks: at the first word of each phrase (the utterance's first,
/// and each after a pause of at least 0.15 s), the way a speaker marks a new thought.
#[must_use]
pub fn nod_times(u: &Utterance) -> Vec<f32> {
    let mut out: Vec<f32> = Vec::new();
    let mut pause_end = Some(0.0f32);
    let mut pause_len = f32::INFINITY;
    let mut words = u.words.iter().peekable();
    for p in &u.phones {
        if viseme_of(&p.symbol) == Some("sil") {
            if pause_end.is_none() {
                pause_len = 0.0;
            }
            pause_len += p.end - p.start;
            pause_end = Some(p.end);
            continue;
        }
        if let Some(end) = pause_end.take()
            && pause_len >= 0.15
        {
            // The first word that starts from here on.
            while words.peek().is_some_and(|w| w.start + 1e-3 < end.min(p.start)) {
                words.next();
            }
            if let Some(w) = words.next() {
                out.push(w.start);
            }
        }
    }
    out
}

/// Blink times (seconds) over `duration`: the first within about a second and a half, then every
/// 2 to 6 seconds, irregularly but the same for the same `seed`.
#[must_use]
pub fn blink_times(duration: f32, seed: u64) -> Vec<f32> {
    let mut state = seed ^ 0x9E37_79B9_7F4A_7C15;
    let mut next = || {
        // SplitMix64: a small, fixed, good-enough generator.
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f32 / (1u64 << 53) as f32
    };
    let mut out = Vec::new();
    let mut t = 0.4 + next() * 1.1;
    while t < duration {
        out.push(t);
        t += 2.0 + next() * 4.0;
    }
    out
}

/// Adds a `blink` curve to `curves` with a blink at each of `times`: the lids close in 60 ms,
/// stay shut for 40 ms and open in 120 ms, each edge eased.
pub fn add_blinks(curves: &mut FaceCurves, times: &[f32]) {
    let mut c = vec![0.0f32; curves.frames];
    for (f, w) in c.iter_mut().enumerate() {
        let t = curves.time(f);
        for &b in times {
            let x = t - b;
            let v = if (0.0..0.06).contains(&x) {
                crate::math::smoothstep(x / 0.06)
            } else if (0.06..0.10).contains(&x) {
                1.0
            } else if (0.10..0.22).contains(&x) {
                1.0 - crate::math::smoothstep((x - 0.10) / 0.12)
            } else {
                0.0
            };
            *w = w.max(v);
        }
    }
    curves.curves.push(("blink", c));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn utterance(spec: &[(&str, f32)], end: f32) -> Utterance {
        let starts: Vec<(String, f32)> = spec.iter().map(|(s, t)| ((*s).to_string(), *t)).collect();
        Utterance::from_starts(&starts, Vec::new(), end)
    }

    #[test]
    fn espeak_mnemonics_map_to_visemes() {
        for (p, v) in [
            ("p", Some("PP")),
            ("'aI", Some("aa")),
            ("oU", Some("O")),
            ("D", Some("TH")),
            ("e@", Some("E")),
            ("u:", Some("U")),
            ("_:", Some("sil")),
            ("h", None),
            ("tS", Some("CH")),
            ("i:", Some("I")),
        ] {
            assert_eq!(viseme_of(p), v, "{p}");
        }
    }

    #[test]
    fn a_vowel_peaks_at_its_time_and_nothing_snaps() {
        // "hello there": h @ l oU, D e@, pause.
        let u = utterance(
            &[("h", 0.011), ("@", 0.062), ("l", 0.123), ("oU", 0.196), ("D", 0.319), ("e@", 0.403), ("_:", 0.664)],
            0.82,
        );
        let c = viseme_curves(&u, 100.0);
        let o = c.get("O").unwrap();
        let peak =
            (1..o.len() - 1).filter(|&f| o[f] >= o[f - 1] && o[f] > o[f + 1]).map(|f| c.time(f)).collect::<Vec<_>>();
        assert!(peak.iter().any(|t| (t - 0.196).abs() <= 0.04), "oU peaks at {peak:?}");
        // Smooth: no sample jumps by more than a fifth of the range in 10 ms.
        for (name, curve) in &c.curves {
            for w in curve.windows(2) {
                assert!((w[1] - w[0]).abs() < 0.2, "{name} jumps {} -> {}", w[0], w[1]);
            }
        }
        // The pause brings the mouth to rest.
        let rest: f32 = c.curves.iter().map(|(_, v)| v[75]).sum();
        assert!(rest < 0.2, "{rest}");
    }

    #[test]
    fn the_head_nods_at_each_phrase() {
        let mut u = utterance(
            &[
                ("h", 0.0),
                ("@", 0.05),
                ("l", 0.1),
                ("oU", 0.15),
                ("_:", 0.3),
                ("D", 0.6),
                ("e@", 0.7),
                ("_", 0.9),
                ("w", 0.95),
            ],
            1.1,
        );
        u.words = [("hello", 0.0), ("there", 0.6), ("we", 0.95)]
            .iter()
            .enumerate()
            .map(|(i, (t, s))| Word { text: (*t).into(), at: i * 6, start: *s, end: *s + 0.2 })
            .collect();
        // A nod at the first word and after the 0.3 s pause, not after the 0.05 s one.
        assert_eq!(nod_times(&u), vec![0.0, 0.6]);
    }

    #[test]
    fn blinks_are_spaced_and_eased() {
        let times = blink_times(20.0, 7);
        assert!(times.len() >= 3, "{times:?}");
        assert!(times.windows(2).all(|w| (2.0..=6.0).contains(&(w[1] - w[0]))), "{times:?}");
        assert_eq!(blink_times(20.0, 7), times, "the same seed blinks the same");
        let mut c = FaceCurves { fps: 60.0, frames: 1200, curves: Vec::new() };
        add_blinks(&mut c, &times);
        let b = c.get("blink").unwrap();
        assert!(b.iter().any(|w| (*w - 1.0).abs() < 1e-6));
        assert!(b.windows(2).all(|w| (w[1] - w[0]).abs() < 0.5));
    }
}
