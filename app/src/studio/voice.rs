//! The voice of a performance, played with the preview: it starts where the playhead is, stops
//! on pause, and starts again from the new place after a seek, a loop or a new performance. It
//! plays at speed 1 only (a voice sped up or slowed down is not what the export holds). Where
//! there is no sound device the studio says so once and plays silently.

use std::{sync::Arc, time::Instant};

use crate::audio::Player;

use super::StudioApp;

/// How far the voice may drift from the playhead, seconds, before it is started again there.
const DRIFT: f32 = 0.15;

/// The studio's sound output.
pub struct VoiceOut {
    /// The ALSA device it plays on (`default`: the desktop's; tests use `null`).
    pub device: String,
    /// The voice is not played.
    pub muted: bool,
    /// Why sound cannot play here, after the first try failed (not tried again).
    pub unavailable: Option<String>,
    /// What plays: the player, its samples, the playhead time it started at and when.
    playing: Option<(Player, Arc<[i16]>, f32, Instant)>,
}

impl Default for VoiceOut {
    fn default() -> Self {
        Self { device: "default".into(), muted: false, unavailable: None, playing: None }
    }
}

impl VoiceOut {
    /// Whether a voice is playing now.
    #[must_use]
    pub fn is_playing(&self) -> bool {
        self.playing.as_ref().is_some_and(|(p, ..)| !p.finished())
    }

    /// Samples of the current voice handed to the device so far (from where it started).
    #[must_use]
    pub fn played(&self) -> usize {
        self.playing.as_ref().map_or(0, |(p, ..)| p.played())
    }
}

impl StudioApp {
    /// Starts, keeps or stops the voice so that it follows the playhead.
    pub(super) fn sync_voice(&mut self) {
        let s = &self.session;
        let speed = if s.speed > 0.0 { s.speed } else { 1.0 };
        let voice = s
            .performance
            .as_ref()
            .and_then(|p| p.voice.as_ref())
            .filter(|_| s.playing && (speed - 1.0).abs() < 1e-3 && s.shown_trial.is_none() && !self.voice.muted);
        let Some(v) = voice else {
            self.voice.playing = None;
            return;
        };
        let time = s.time;
        let in_step = self.voice.playing.as_ref().is_some_and(|(_, samples, start, at)| {
            Arc::ptr_eq(samples, &v.samples) && (start + at.elapsed().as_secs_f32() - time).abs() < DRIFT
        });
        if in_step || self.voice.unavailable.is_some() {
            return;
        }
        self.voice.playing = None;
        let from = (time.max(0.0) * v.rate as f32) as usize;
        if from >= v.samples.len() {
            return;
        }
        match Player::start(&self.voice.device, v.rate, v.samples.clone(), from) {
            Ok(p) => self.voice.playing = Some((p, v.samples.clone(), time, Instant::now())),
            Err(e) => self.voice.unavailable = Some(e),
        }
    }
}
