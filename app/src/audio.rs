//! Plays a mono 16-bit voice (a performance's speech) through ALSA's C library, loaded at run
//! time (`libasound.so.2`), so the binary builds and runs without it: where there is no library
//! or no sound device, [`Player::start`] says so and the studio plays silently.
//!
//! One thread per playback writes the samples in short blocks and checks between blocks whether
//! it was told to stop; stopping drops what is queued in the device, so a pause or a seek is
//! heard at once. Desktop sound servers (PulseAudio, PipeWire) are reached through ALSA's
//! `default` device.
//!
//! Like `espeak.rs`, this module calls foreign code; each unsafe block says what it relies on.
#![allow(unsafe_code)]

use std::{
    ffi::{CString, c_char, c_int, c_long, c_uint, c_ulong, c_void},
    sync::{
        Arc,
        atomic::{AtomicBool, AtomicUsize, Ordering},
    },
    thread::JoinHandle,
};

/// `SND_PCM_STREAM_PLAYBACK`.
const STREAM_PLAYBACK: c_int = 0;
/// `SND_PCM_FORMAT_S16_LE`.
const FORMAT_S16_LE: c_int = 2;
/// `SND_PCM_ACCESS_RW_INTERLEAVED`.
const ACCESS_RW_INTERLEAVED: c_int = 3;
/// The device's buffer, microseconds: short, so that a stop is heard promptly.
const LATENCY_US: c_uint = 80_000;
/// Samples written at a time (about 12 ms at 22 kHz).
const BLOCK: usize = 256;

type Pcm = *mut c_void;

/// ALSA's entry points.
struct Lib {
    _lib: libloading::Library,
    open: unsafe extern "C" fn(*mut Pcm, *const c_char, c_int, c_int) -> c_int,
    set_params: unsafe extern "C" fn(Pcm, c_int, c_int, c_uint, c_uint, c_int, c_uint) -> c_int,
    writei: unsafe extern "C" fn(Pcm, *const c_void, c_ulong) -> c_long,
    recover: unsafe extern "C" fn(Pcm, c_int, c_int) -> c_int,
    drain: unsafe extern "C" fn(Pcm) -> c_int,
    drop: unsafe extern "C" fn(Pcm) -> c_int,
    close: unsafe extern "C" fn(Pcm) -> c_int,
}

fn load() -> Result<Lib, String> {
    // SAFETY: loading ALSA's library runs its initialisers only.
    let lib = unsafe { libloading::Library::new("libasound.so.2") }
        .map_err(|e| format!("no sound library (ALSA's libasound.so.2): {e}"))?;
    let missing = |e: libloading::Error| format!("the ALSA library lacks a function: {e}");
    // SAFETY: the signatures are those of `alsa/pcm.h` (alsa-lib 1.0.16 and later).
    unsafe {
        Ok(Lib {
            open: *lib.get(b"snd_pcm_open\0").map_err(missing)?,
            set_params: *lib.get(b"snd_pcm_set_params\0").map_err(missing)?,
            writei: *lib.get(b"snd_pcm_writei\0").map_err(missing)?,
            recover: *lib.get(b"snd_pcm_recover\0").map_err(missing)?,
            drain: *lib.get(b"snd_pcm_drain\0").map_err(missing)?,
            drop: *lib.get(b"snd_pcm_drop\0").map_err(missing)?,
            close: *lib.get(b"snd_pcm_close\0").map_err(missing)?,
            _lib: lib,
        })
    }
}

/// An open playback device, handed to the thread that writes to it.
struct Device {
    lib: Lib,
    pcm: Pcm,
}

// SAFETY: an ALSA PCM handle may be used from any thread as long as one thread uses it at a
// time; the device moves to the playback thread and only that thread touches it.
unsafe impl Send for Device {}

impl Device {
    /// Opens `name` (`default`, `null`, `hw:0`) for mono 16-bit playback at `rate`.
    fn open(name: &str, rate: u32) -> Result<Self, String> {
        let lib = load()?;
        let cname = CString::new(name).map_err(|_| format!("bad sound device name {name:?}"))?;
        let mut pcm: Pcm = std::ptr::null_mut();
        // SAFETY: `pcm` receives the handle; `cname` is a valid C string for the call.
        let e = unsafe { (lib.open)(&mut pcm, cname.as_ptr(), STREAM_PLAYBACK, 0) };
        if e < 0 || pcm.is_null() {
            return Err(format!("no sound device ({name:?} cannot be opened: ALSA error {e})"));
        }
        // SAFETY: `pcm` is the open handle.
        let e = unsafe { (lib.set_params)(pcm, FORMAT_S16_LE, ACCESS_RW_INTERLEAVED, 1, rate, 1, LATENCY_US) };
        if e < 0 {
            // SAFETY: closing the handle opened above, once.
            unsafe { (lib.close)(pcm) };
            return Err(format!("the sound device {name:?} cannot play {rate} Hz mono (ALSA error {e})"));
        }
        Ok(Self { lib, pcm })
    }

    /// Writes one block; false when the device failed and could not be recovered.
    fn write(&mut self, block: &[i16]) -> bool {
        let mut rest = block;
        while !rest.is_empty() {
            // SAFETY: `rest` holds `rest.len()` mono frames of 16-bit samples.
            let n = unsafe { (self.lib.writei)(self.pcm, rest.as_ptr().cast(), rest.len() as c_ulong) };
            if n < 0 {
                // An underrun or a suspend: recover and go on; anything else ends playback.
                // SAFETY: `pcm` is open; the error code is the one writei returned.
                if unsafe { (self.lib.recover)(self.pcm, n as c_int, 1) } < 0 {
                    return false;
                }
            } else {
                rest = &rest[(n as usize).min(rest.len())..];
            }
        }
        true
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        // SAFETY: `pcm` is open and closed once, here.
        unsafe { (self.lib.close)(self.pcm) };
    }
}

/// A voice playing on a sound device; dropping it stops the sound.
pub struct Player {
    stop: Arc<AtomicBool>,
    played: Arc<AtomicUsize>,
    thread: Option<JoinHandle<()>>,
}

impl Player {
    /// Plays `samples` (mono, `rate` per second) from sample `from` on the sound device `device`
    /// (`"default"` for the desktop's).
    ///
    /// # Errors
    /// When there is no ALSA library or the device cannot be opened for this sound: what is
    /// missing, in words.
    pub fn start(device: &str, rate: u32, samples: Arc<[i16]>, from: usize) -> Result<Self, String> {
        let mut dev = Device::open(device, rate)?;
        let stop = Arc::new(AtomicBool::new(false));
        let played = Arc::new(AtomicUsize::new(0));
        let (stop2, played2) = (stop.clone(), played.clone());
        let thread = std::thread::Builder::new()
            .name("voice".into())
            .spawn(move || {
                let rest = samples.get(from..).unwrap_or(&[]);
                for block in rest.chunks(BLOCK) {
                    if stop2.load(Ordering::Relaxed) || !dev.write(block) {
                        break;
                    }
                    played2.fetch_add(block.len(), Ordering::Relaxed);
                }
                // SAFETY: `pcm` is open; drop discards what is queued (a stop), drain plays it out.
                unsafe {
                    if stop2.load(Ordering::Relaxed) {
                        (dev.lib.drop)(dev.pcm);
                    } else {
                        (dev.lib.drain)(dev.pcm);
                    }
                }
            })
            .map_err(|e| format!("cannot start the sound thread: {e}"))?;
        Ok(Self { stop, played, thread: Some(thread) })
    }

    /// Samples handed to the device so far.
    #[must_use]
    pub fn played(&self) -> usize {
        self.played.load(Ordering::Relaxed)
    }

    /// Whether it has handed every sample to the device (or stopped).
    #[must_use]
    pub fn finished(&self) -> bool {
        self.thread.as_ref().is_none_or(JoinHandle::is_finished)
    }
}

impl Drop for Player {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ALSA's `null` device takes every sample and plays nothing; it exists wherever alsa-lib
    /// is installed, with or without a sound card.
    fn null_device_available() -> bool {
        match Device::open("null", 22_050) {
            Ok(_) => true,
            Err(e) => {
                eprintln!("skipped: {e}");
                false
            }
        }
    }

    #[test]
    fn every_sample_reaches_the_device_from_where_playback_starts() {
        if !null_device_available() {
            return;
        }
        let samples: Arc<[i16]> = (0..30_000).map(|i| ((i % 200) as i16 - 100) * 50).collect::<Vec<_>>().into();
        let p = Player::start("null", 22_050, samples, 10_000).expect("plays on the null device");
        let t0 = std::time::Instant::now();
        while !p.finished() && t0.elapsed().as_secs() < 10 {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        assert_eq!(p.played(), 20_000);
    }

    #[test]
    fn a_missing_device_is_an_error_in_words() {
        let e = Player::start("no-such-device-here", 22_050, vec![0i16; 10].into(), 0).err().expect("no device");
        assert!(e.contains("no-such-device-here") || e.contains("no sound library"), "{e}");
    }

    #[test]
    fn the_desktop_device_plays_or_says_why_not() {
        match Player::start("default", 22_050, vec![0i16; 2_205].into(), 0) {
            Ok(p) => drop(p),
            Err(e) => assert!(e.contains("sound"), "{e}"),
        }
    }
}
