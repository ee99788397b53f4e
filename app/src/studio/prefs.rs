//! Preferences and the settings file: retarget options, overlays and playback, and the recent
//! files, kept in `studio.json` in the studio's settings folder.

use std::path::{Path, PathBuf};

use retarget_core::retarget::{RetargetOptions, RootScale};

use super::{Command, StudioApp};

/// What the studio remembers between runs besides the recent files (`studio.json` in the
/// settings folder): retarget options, overlays and playback.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, rename_all = "camelCase")]
pub struct Prefs {
    /// Root translation scaling.
    pub root_scale: RootScale,
    /// Foot-plant enforcement.
    pub foot_plant: bool,
    /// Overlays.
    pub show_mesh: bool,
    /// Skeleton over meshes.
    pub show_skeleton: bool,
    /// The source's foot paths.
    pub show_source_paths: bool,
    /// The target's paths without foot plants.
    pub show_raw_paths: bool,
    /// Contact markers.
    pub show_contacts: bool,
    /// The foot plot.
    pub show_plot: bool,
    /// Playback speed.
    pub speed: f32,
    /// Playback loops.
    pub looping: bool,
}

impl Default for Prefs {
    fn default() -> Self {
        let o = RetargetOptions::default();
        Self {
            root_scale: o.root_scale,
            foot_plant: o.foot_plant,
            show_mesh: true,
            show_skeleton: true,
            show_source_paths: true,
            show_raw_paths: true,
            show_contacts: true,
            show_plot: true,
            speed: 1.0,
            looping: true,
        }
    }
}

/// The settings file's contents.
#[derive(Debug, Default, serde::Serialize, serde::Deserialize)]
#[serde(default)]
struct SettingsFile {
    recent: Vec<PathBuf>,
    prefs: Prefs,
}

impl StudioApp {
    /// Adds a file to the recent list (and saves the list when the studio has a config folder).
    pub(super) fn remember(&mut self, path: &Path) {
        let p = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        self.recent.retain(|r| r != &p);
        self.recent.insert(0, p);
        self.recent.truncate(10);
        self.save_settings();
    }

    /// The preferences as they are now.
    #[must_use]
    pub fn prefs(&self) -> Prefs {
        let s = &self.session;
        Prefs {
            root_scale: s.options.root_scale,
            foot_plant: s.options.foot_plant,
            show_mesh: self.show_mesh,
            show_skeleton: self.show_skeleton,
            show_source_paths: self.show_source_paths,
            show_raw_paths: self.show_raw_paths,
            show_contacts: self.show_contacts,
            show_plot: self.show_plot,
            speed: if s.speed > 0.0 { s.speed } else { 1.0 },
            looping: !s.no_loop,
        }
    }

    /// Applies preferences (the retarget options through the session's commands).
    pub fn set_prefs(&mut self, p: Prefs) {
        self.show_mesh = p.show_mesh;
        self.show_skeleton = p.show_skeleton;
        self.show_source_paths = p.show_source_paths;
        self.show_raw_paths = p.show_raw_paths;
        self.show_contacts = p.show_contacts;
        self.show_plot = p.show_plot;
        let options = RetargetOptions { root_scale: p.root_scale, foot_plant: p.foot_plant };
        if options != self.session.options {
            self.session.apply(Command::SetOptions(options));
        }
        self.session.apply(Command::SetSpeed(p.speed));
        self.session.apply(Command::SetLoop(p.looping));
    }

    /// Writes the recent files and preferences to the settings folder (when there is one).
    pub(super) fn save_settings(&mut self) {
        let Some(dir) = &self.config else { return };
        let prefs = self.prefs();
        let file = SettingsFile { recent: self.recent.clone(), prefs };
        let Ok(text) = serde_json::to_string_pretty(&file) else { return };
        let _ = std::fs::create_dir_all(dir);
        if crate::save::write_atomic(&dir.join("studio.json"), text.as_bytes()).is_ok() {
            self.saved_prefs = prefs;
        }
    }

    /// Uses `dir` for settings and reads the recent files and preferences from it (a missing
    /// or unreadable file leaves the defaults).
    pub fn set_config_dir(&mut self, dir: PathBuf) {
        if let Ok(text) = std::fs::read_to_string(dir.join("studio.json"))
            && let Ok(file) = serde_json::from_str::<SettingsFile>(&text)
        {
            self.recent = file.recent.into_iter().take(10).collect();
            self.set_prefs(file.prefs);
        }
        self.saved_prefs = self.prefs();
        self.config = Some(dir);
    }
}

/// The studio's settings folder: `$XDG_CONFIG_HOME/retarget-studio`, else
/// `~/.config/retarget-studio`.
pub(super) fn config_dir() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_CONFIG_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))?;
    Some(base.join("retarget-studio"))
}
