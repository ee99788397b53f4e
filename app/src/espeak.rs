//! Text to speech through espeak-ng's C library, loaded at run time (`libespeak-ng.so.1` and its
//! platform equivalents), so the binary builds and runs without it and `retarget speak` says
//! what to install where it is missing.
//!
//! espeak-ng synthesises in one process-wide state, so calls are serialised by a lock. In its
//! synchronous mode the callback runs on the calling thread before `espeak_Synchronize`
//! returns; it collects the samples and the events (phonemes with their audio times, words with
//! their place in the text) into a thread-local buffer.
//!
//! espeak-ng keeps some state between texts: the same text said again in one process can come
//! out some tens of milliseconds longer (a clause's pause). Everything that must agree with the
//! voice (marks, mouth shapes) is therefore taken from one synthesis, never from a second.
//!
//! This is the project's only unsafe code outside tests: the foreign calls and the callback that
//! reads espeak-ng's event list. Each block says what it relies on.
#![allow(unsafe_code)]

use std::{
    cell::RefCell,
    ffi::{CString, c_char, c_int, c_short, c_uint, c_void},
    sync::Mutex,
};

use retarget_core::face::speech::{Utterance, Word};

/// What espeak-ng said.
#[derive(Clone, Debug, Default)]
pub struct Speech {
    /// Samples per second.
    pub sample_rate: u32,
    /// Mono 16-bit samples.
    pub samples: Vec<i16>,
    /// Phonemes and words with their times.
    pub utterance: Utterance,
}

/// `espeak_EVENT` of `speak_lib.h`.
#[repr(C)]
struct Event {
    kind: c_int,
    unique_identifier: c_uint,
    text_position: c_int,
    length: c_int,
    audio_position: c_int,
    sample: c_int,
    user_data: *mut c_void,
    id: [u8; 8],
}

const EVENT_LIST_TERMINATED: c_int = 0;
const EVENT_WORD: c_int = 1;
const EVENT_PHONEME: c_int = 7;
const AUDIO_OUTPUT_SYNCHRONOUS: c_int = 2;
const INITIALIZE_PHONEME_EVENTS: c_int = 0x0001;
const INITIALIZE_DONT_EXIT: c_int = 0x8000;
const POS_CHARACTER: c_int = 1;
const CHARS_UTF8: c_uint = 1;

type SynthCallback = unsafe extern "C" fn(*mut c_short, c_int, *mut Event) -> c_int;

/// The library's entry points.
struct Lib {
    _lib: libloading::Library,
    set_voice: unsafe extern "C" fn(*const c_char) -> c_int,
    synth: unsafe extern "C" fn(*const c_void, usize, c_uint, c_int, c_uint, c_uint, *mut c_uint, *mut c_void) -> c_int,
    synchronize: unsafe extern "C" fn() -> c_int,
    sample_rate: u32,
}

/// Collected by the callback.
#[derive(Default)]
struct Collected {
    samples: Vec<i16>,
    phonemes: Vec<(String, f32)>,
    words: Vec<(usize, usize, f32)>,
}

thread_local! {
    static COLLECTED: RefCell<Collected> = RefCell::new(Collected::default());
}

static LIB: Mutex<Option<Result<Lib, String>>> = Mutex::new(None);

/// The names the library goes by.
const NAMES: &[&str] =
    &["libespeak-ng.so.1", "libespeak-ng.so", "libespeak-ng.1.dylib", "libespeak-ng.dylib", "libespeak-ng.dll"];

fn load() -> Result<Lib, String> {
    let mut last = String::new();
    for name in NAMES {
        // SAFETY: loading espeak-ng runs its (trivial) library initialisers; nothing else is
        // loaded under these names.
        match unsafe { libloading::Library::new(name) } {
            Ok(lib) => return init(lib),
            Err(e) => last = e.to_string(),
        }
    }
    Err(format!(
        "espeak-ng is not installed (install the `espeak-ng` package: apt install espeak-ng, brew install espeak-ng); {last}"
    ))
}

fn init(lib: libloading::Library) -> Result<Lib, String> {
    let missing = |e: libloading::Error| format!("the espeak-ng library lacks a function: {e}");
    // SAFETY: the signatures are those of `speak_lib.h` (espeak-ng 1.49 to 1.52).
    unsafe {
        let initialize: unsafe extern "C" fn(c_int, c_int, *const c_char, c_int) -> c_int =
            *lib.get(b"espeak_Initialize\0").map_err(missing)?;
        let set_callback: unsafe extern "C" fn(Option<SynthCallback>) =
            *lib.get(b"espeak_SetSynthCallback\0").map_err(missing)?;
        let set_voice = *lib.get(b"espeak_SetVoiceByName\0").map_err(missing)?;
        let synth = *lib.get(b"espeak_Synth\0").map_err(missing)?;
        let synchronize = *lib.get(b"espeak_Synchronize\0").map_err(missing)?;
        let rate =
            initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, std::ptr::null(), INITIALIZE_PHONEME_EVENTS | INITIALIZE_DONT_EXIT);
        if rate <= 0 {
            return Err(format!("espeak-ng could not start (its data files may be missing; code {rate})"));
        }
        set_callback(Some(callback));
        Ok(Lib { _lib: lib, set_voice, synth, synchronize, sample_rate: rate as u32 })
    }
}

/// Receives audio and events from espeak-ng during `espeak_Synchronize`.
unsafe extern "C" fn callback(wav: *mut c_short, count: c_int, events: *mut Event) -> c_int {
    COLLECTED.with(|c| {
        let mut c = c.borrow_mut();
        if !wav.is_null() && count > 0 {
            // SAFETY: espeak-ng passes `count` valid samples at `wav`.
            let samples = unsafe { std::slice::from_raw_parts(wav, count as usize) };
            c.samples.extend_from_slice(samples);
        }
        let mut e = events;
        // SAFETY: the event list ends with an event of type LIST_TERMINATED.
        while !e.is_null() && unsafe { (*e).kind } != EVENT_LIST_TERMINATED {
            let ev = unsafe { &*e };
            let time = ev.audio_position as f32 / 1000.0;
            match ev.kind {
                EVENT_PHONEME => {
                    let end = ev.id.iter().position(|b| *b == 0).unwrap_or(8);
                    c.phonemes.push((String::from_utf8_lossy(&ev.id[..end]).into_owned(), time));
                }
                // A word event at text position 0 names no word (espeak-ng sends one after a
                // clause's pause).
                EVENT_WORD if ev.text_position > 0 => {
                    c.words.push((ev.text_position as usize - 1, ev.length.max(0) as usize, time));
                }
                _ => {}
            }
            // SAFETY: within the list, before its terminator.
            e = unsafe { e.add(1) };
        }
    });
    0
}

/// Speaks `text` with `voice` (an espeak-ng voice name: `en`, `en-us`, `de`).
///
/// # Errors
/// When espeak-ng is not installed, does not know the voice, or fails.
pub fn speak(text: &str, voice: &str) -> Result<Speech, String> {
    let mut guard = LIB.lock().map_err(|_| "espeak-ng failed earlier in this process".to_string())?;
    let lib = match guard.get_or_insert_with(load) {
        Ok(l) => l,
        Err(e) => return Err(e.clone()),
    };
    let c = synthesize(lib, text, voice)?;
    let rate = lib.sample_rate;
    let duration = c.samples.len() as f32 / rate as f32;
    let chars: Vec<char> = text.chars().collect();
    let mut words: Vec<Word> = c
        .words
        .iter()
        .map(|&(at, len, start)| Word { text: chars.iter().skip(at).take(len).collect(), at, start, end: duration })
        .collect();
    for i in 1..words.len() {
        let next = words[i].start;
        words[i - 1].end = next.max(words[i - 1].start);
    }
    Ok(Speech {
        sample_rate: rate,
        samples: c.samples,
        utterance: Utterance::from_starts(&c.phonemes, words, duration),
    })
}

/// Synthesises `text` with `voice` and returns what the callback collected.
fn synthesize(lib: &Lib, text: &str, voice: &str) -> Result<Collected, String> {
    let voice_c = CString::new(voice).map_err(|_| format!("the voice name {voice:?} contains a NUL"))?;
    let text_c = CString::new(text).map_err(|_| "the text contains a NUL character".to_string())?;
    COLLECTED.with(|c| *c.borrow_mut() = Collected::default());
    // SAFETY: the pointers are valid NUL-terminated strings for the duration of the calls; the
    // synchronous mode finishes (and calls `callback` on this thread) before `synchronize`
    // returns.
    unsafe {
        if (lib.set_voice)(voice_c.as_ptr()) != 0 {
            return Err(format!("espeak-ng has no voice {voice:?} (see `espeak-ng --voices`)"));
        }
        let bytes = text_c.as_bytes_with_nul();
        let r = (lib.synth)(
            bytes.as_ptr().cast(),
            bytes.len(),
            0,
            POS_CHARACTER,
            0,
            CHARS_UTF8,
            std::ptr::null_mut(),
            std::ptr::null_mut(),
        );
        if r != 0 {
            return Err(format!("espeak-ng could not synthesise the text (code {r})"));
        }
        (lib.synchronize)();
    }
    Ok(COLLECTED.with(|c| std::mem::take(&mut *c.borrow_mut())))
}

/// A mono 16-bit PCM WAV file of `samples`.
#[must_use]
pub fn wav(samples: &[i16], sample_rate: u32) -> Vec<u8> {
    let data = (samples.len() * 2) as u32;
    let mut out = Vec::with_capacity(44 + samples.len() * 2);
    out.extend_from_slice(b"RIFF");
    out.extend_from_slice(&(36 + data).to_le_bytes());
    out.extend_from_slice(b"WAVEfmt ");
    out.extend_from_slice(&16u32.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes()); // PCM
    out.extend_from_slice(&1u16.to_le_bytes()); // mono
    out.extend_from_slice(&sample_rate.to_le_bytes());
    out.extend_from_slice(&(sample_rate * 2).to_le_bytes());
    out.extend_from_slice(&2u16.to_le_bytes());
    out.extend_from_slice(&16u16.to_le_bytes());
    out.extend_from_slice(b"data");
    out.extend_from_slice(&data.to_le_bytes());
    for s in samples {
        out.extend_from_slice(&s.to_le_bytes());
    }
    out
}
