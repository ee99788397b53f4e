//! The house rules `ARCHITECTURE.md` states, checked on the source tree itself: the crate
//! boundaries ("never depends on"), the size limits that keep files and functions readable, and
//! that the document names every folder it describes. Each test reads files only; none builds or
//! runs the code it checks (the dependency rules ask `cargo metadata`, which reads the manifests).

use std::path::{Path, PathBuf};

use retarget_tests::repo_root;

/// No Rust source file in a crate's `src/` is longer than this.
const MAX_FILE_LINES: usize = 900;
/// No function in `core/src` is longer than this, from its `fn` line to its closing brace.
const MAX_CORE_FN_LINES: usize = 120;
/// No file of the CLI (one per subcommand, plus the shared dispatch) is this long or longer.
const MAX_CLI_FILE_LINES: usize = 250;

/// Every `.rs` file under `dir`, sorted, as paths relative to the repository root.
fn rust_files(dir: &str) -> Vec<PathBuf> {
    let root = repo_root();
    let mut out = Vec::new();
    let mut todo = vec![root.join(dir)];
    while let Some(d) = todo.pop() {
        let entries = std::fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display()));
        for e in entries {
            let p = e.expect("directory entry").path();
            if p.is_dir() {
                todo.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p.strip_prefix(&root).expect("under the root").to_path_buf());
            }
        }
    }
    out.sort();
    assert!(!out.is_empty(), "no Rust files under {dir}");
    out
}

fn read(rel: &Path) -> String {
    std::fs::read_to_string(repo_root().join(rel)).unwrap_or_else(|e| panic!("{}: {e}", rel.display()))
}

/// The source with comments, string and character literals blanked to spaces (newlines kept, so
/// line numbers hold): what is left is code, for token checks and brace counting.
fn code_only(src: &str) -> String {
    let c: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(src.len());
    let mut i = 0;
    while i < c.len() {
        if let Some(end) = literal_or_comment_end(&c, i) {
            out.extend(c[i..end].iter().map(|&ch| if ch == '\n' { '\n' } else { ' ' }));
            i = end;
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

/// Where the comment or the string or character literal that starts at `i` ends (exclusive);
/// `None` when none starts there.
fn literal_or_comment_end(c: &[char], i: usize) -> Option<usize> {
    let at = |k: usize| c.get(k).copied();
    // Past the closing `quote`, skipping escaped characters.
    let closed = |quote: char| {
        let mut j = i + 1;
        while j < c.len() && c[j] != quote {
            j += if c[j] == '\\' { 2 } else { 1 };
        }
        (j + 1).min(c.len())
    };
    match (c[i], at(i + 1)) {
        ('/', Some('/')) => Some(c[i..].iter().position(|&x| x == '\n').map_or(c.len(), |n| i + n)),
        ('/', Some('*')) => {
            // Block comments nest.
            let (mut depth, mut j) = (0, i);
            while j < c.len() {
                match (c[j], at(j + 1)) {
                    ('/', Some('*')) => (depth, j) = (depth + 1, j + 2),
                    ('*', Some('/')) => {
                        (depth, j) = (depth - 1, j + 2);
                        if depth == 0 {
                            break;
                        }
                    }
                    _ => j += 1,
                }
            }
            Some(j.min(c.len()))
        }
        ('"', _) => Some(closed('"')),
        // A character literal ('x', '\n', '\u{1F600}'); a lifetime ('a) has no closing quote.
        ('\'', Some(next)) if next == '\\' || at(i + 2) == Some('\'') => Some(closed('\'')),
        ('r' | 'b', _) if i == 0 || !(c[i - 1].is_alphanumeric() || c[i - 1] == '_') => raw_string_end(c, i),
        _ => None,
    }
}

/// The end of a raw string (`r".."`, `r#".."#`, `br".."`) that starts at `i`, if one does.
fn raw_string_end(c: &[char], i: usize) -> Option<usize> {
    let mut j = i + usize::from(c[i] == 'b');
    if c.get(j) != Some(&'r') {
        return None;
    }
    j += 1;
    let hashes = c[j..].iter().take_while(|&&x| x == '#').count();
    j += hashes;
    if c.get(j) != Some(&'"') {
        return None;
    }
    j += 1;
    while j < c.len() && !(c[j] == '"' && (1..=hashes).all(|k| c.get(j + k) == Some(&'#'))) {
        j += 1;
    }
    Some((j + 1 + hashes).min(c.len()))
}

/// Every function with a body: (name, line of its `fn`, lines from there to its closing brace).
fn function_lengths(src: &str) -> Vec<(String, usize, usize)> {
    let code = code_only(src);
    let c: Vec<char> = code.chars().collect();
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    let mut out = Vec::new();
    let mut open: Vec<(String, usize, usize)> = Vec::new(); // name, line, brace depth outside it
    // A `fn` seen but its body not yet opened: name, line, bracket depth at the `fn`.
    let mut pending: Option<(String, usize, usize)> = None;
    let (mut line, mut depth, mut brackets) = (1, 0usize, 0usize);
    let mut i = 0;
    while i < c.len() {
        let ch = c[i];
        match ch {
            '\n' => line += 1,
            'f' if c.get(i + 1) == Some(&'n') && (i == 0 || !ident(c[i - 1])) && c.get(i + 2) == Some(&' ') => {
                // `fn name`: a function pointer type (`fn(u32)`) has no name and is skipped.
                let mut j = i + 2;
                while c.get(j) == Some(&' ') {
                    j += 1;
                }
                let name: String = c[j..].iter().take_while(|&&x| ident(x)).collect();
                if !name.is_empty() && pending.is_none() {
                    pending = Some((name, line, brackets));
                }
                i = j;
                continue;
            }
            '(' | '[' => brackets += 1,
            ')' | ']' => brackets = brackets.saturating_sub(1),
            '{' => {
                if let Some((name, at, _)) = pending.take() {
                    open.push((name, at, depth));
                }
                depth += 1;
            }
            '}' => {
                depth = depth.saturating_sub(1);
                if open.last().is_some_and(|o| o.2 == depth) {
                    let (name, at, _) = open.pop().expect("checked");
                    out.push((name, at, line - at + 1));
                }
            }
            // A declaration without a body (`fn f(&self);` in a trait) ends at its semicolon; one
            // inside brackets (`[u8; 4]` in the signature) does not end it.
            ';' if pending.as_ref().is_some_and(|p| p.2 == brackets) => pending = None,
            _ => {}
        }
        i += 1;
    }
    out
}

#[test]
fn the_scanner_measures_what_it_should() {
    let src = "fn a(x: [u8; 4]) {\n    let s = \"}{\";\n    let c = '}';\n    // }\n}\n\ntrait T {\n    fn d(&self);\n    fn e(&self) {\n    }\n}\nfn b<'x>(f: fn(u32) -> u32) -> &'x str {\n    /* { */ let r = r#\"{\"#;\n    \"\"\n}\n";
    let got = function_lengths(src);
    let want: Vec<(String, usize, usize)> = vec![("a".into(), 1, 5), ("e".into(), 9, 2), ("b".into(), 12, 4)];
    assert_eq!(got, want);
}

#[test]
fn no_source_file_is_over_900_lines() {
    let mut long = Vec::new();
    for dir in ["core/src", "renderer/src", "app/src"] {
        for f in rust_files(dir) {
            let n = read(&f).lines().count();
            if n > MAX_FILE_LINES {
                long.push(format!("{}: {n} lines", f.display()));
            }
        }
    }
    assert!(long.is_empty(), "files over {MAX_FILE_LINES} lines (split them by responsibility):\n{}", long.join("\n"));
}

#[test]
fn no_core_function_is_over_120_lines() {
    let mut long = Vec::new();
    for f in rust_files("core/src") {
        for (name, at, n) in function_lengths(&read(&f)) {
            if n > MAX_CORE_FN_LINES {
                long.push(format!("{}:{at}: fn {name} is {n} lines", f.display()));
            }
        }
    }
    assert!(
        long.is_empty(),
        "functions over {MAX_CORE_FN_LINES} lines (cut them into named steps):\n{}",
        long.join("\n")
    );
}

#[test]
fn every_cli_file_is_a_thin_shell() {
    let files = rust_files("app/src/cli");
    let mut long = Vec::new();
    for f in &files {
        let n = read(f).lines().count();
        if n >= MAX_CLI_FILE_LINES {
            long.push(format!("{}: {n} lines", f.display()));
        }
    }
    assert!(
        long.is_empty(),
        "CLI files of {MAX_CLI_FILE_LINES} lines or more (move the work into core or an app module):\n{}",
        long.join("\n")
    );
}

/// The modules of `app/src` outside `app/src/{front}` (and `main.rs`) whose code names it.
fn users_of_front_end(front: &str) -> Vec<String> {
    let mut users = Vec::new();
    for f in rust_files("app/src") {
        if f.starts_with(format!("app/src/{front}")) || f == Path::new("app/src/main.rs") {
            continue;
        }
        let code = code_only(&read(&f));
        let names = [format!("crate::{front}"), format!("retarget_app::{front}"), format!("super::{front}")];
        if names.iter().any(|n| code.contains(n.as_str())) {
            users.push(f.display().to_string());
        }
    }
    users
}

#[test]
fn only_the_entry_point_uses_the_cli_or_the_studio() {
    // What the two front ends both need lives in core or a shared app module, never in one of them.
    let cli = users_of_front_end("cli");
    assert!(cli.is_empty(), "modules outside app/src/cli/ that use it (move what they need out of it): {cli:?}");
    let studio = users_of_front_end("studio");
    assert!(studio.is_empty(), "modules outside app/src/studio/ that use it: {studio:?}");
}

/// The declared dependencies (normal and build, not dev) of a workspace package, by `cargo metadata`.
fn dependencies_of(package: &str) -> Vec<String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let out = std::process::Command::new(cargo)
        .args(["metadata", "--no-deps", "--format-version", "1", "--offline"])
        .current_dir(repo_root())
        .output()
        .expect("cargo metadata runs");
    assert!(out.status.success(), "cargo metadata: {}", String::from_utf8_lossy(&out.stderr));
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).expect("cargo metadata JSON");
    let pkg = meta["packages"]
        .as_array()
        .and_then(|ps| ps.iter().find(|p| p["name"] == package))
        .unwrap_or_else(|| panic!("package {package} is in the workspace"));
    pkg["dependencies"]
        .as_array()
        .expect("dependencies")
        .iter()
        .filter(|d| d["kind"] != "dev")
        .filter_map(|d| d["name"].as_str().map(str::to_string))
        .collect()
}

/// `file: token` for each of `files` whose code (comments and strings aside) contains a token.
fn tokens_in(files: &[PathBuf], tokens: &[&str]) -> Vec<String> {
    let mut found = Vec::new();
    for f in files {
        let code = code_only(&read(f));
        found.extend(tokens.iter().filter(|t| code.contains(**t)).map(|t| format!("{}: {t}", f.display())));
    }
    found
}

/// `file: token` for each file under `dir` whose code contains one of `tokens`.
fn uses_of(dir: &str, tokens: &[&str]) -> Vec<String> {
    tokens_in(&rust_files(dir), tokens)
}

#[test]
fn core_knows_no_gpu_ui_files_or_threads() {
    let deps = dependencies_of("retarget-core");
    let banned = ["wgpu", "egui", "eframe", "egui-wgpu", "winit", "rfd", "rayon", "retarget-renderer", "retarget-app"];
    let bad: Vec<&String> = deps.iter().filter(|d| banned.contains(&d.as_str())).collect();
    assert!(bad.is_empty(), "core depends on {bad:?}");
    let found = uses_of(
        "core/src",
        &["std::fs", "std::path", "std::thread", "std::process", "std::net", "std::env", "wgpu", "egui", "rayon"],
    );
    assert!(found.is_empty(), "core/src must take bytes and return values (no files, paths or threads): {found:?}");
}

#[test]
fn the_renderer_knows_no_core_ui_or_files() {
    let deps = dependencies_of("retarget-renderer");
    let banned = ["retarget-core", "retarget-app", "egui", "eframe", "egui-wgpu", "winit"];
    let bad: Vec<&String> = deps.iter().filter(|d| banned.contains(&d.as_str())).collect();
    assert!(bad.is_empty(), "the renderer depends on {bad:?}");
    let found = uses_of("renderer/src", &["retarget_core", "egui", "eframe", "std::fs", "std::thread", "std::path"]);
    assert!(found.is_empty(), "renderer/src takes plain draw data: {found:?}");
}

#[test]
fn the_session_model_knows_no_egui() {
    let root = repo_root();
    let mut files: Vec<PathBuf> = Vec::new();
    if root.join("app/src/studio/session.rs").is_file() {
        files.push(PathBuf::from("app/src/studio/session.rs"));
    }
    if root.join("app/src/studio/session").is_dir() {
        files.extend(rust_files("app/src/studio/session"));
    }
    assert!(!files.is_empty(), "app/src/studio/session.rs (or session/) holds the session model");
    let found = tokens_in(&files, &["egui", "eframe", "retarget_renderer", "wgpu"]);
    assert!(found.is_empty(), "the session model is tested without a window: {found:?}");
}

#[test]
fn the_architecture_document_names_every_folder() {
    let root = repo_root();
    let doc = std::fs::read_to_string(root.join("ARCHITECTURE.md")).expect("ARCHITECTURE.md at the root");
    let mut folders: Vec<String> = Vec::new();
    // The tracked top-level folders (the build's `target/` and other ignored ones aside).
    let out =
        std::process::Command::new("git").args(["ls-files"]).current_dir(&root).output().expect("git ls-files runs");
    let listed = String::from_utf8_lossy(&out.stdout).into_owned();
    for l in listed.lines() {
        if let Some((top, _)) = l.split_once('/') {
            let name = format!("{top}/");
            if !folders.contains(&name) {
                folders.push(name);
            }
        }
    }
    assert!(folders.len() > 5, "git ls-files listed the tracked folders: {folders:?}");
    for dir in ["core/src", "app/src"] {
        let mut todo = vec![root.join(dir)];
        while let Some(d) = todo.pop() {
            for e in std::fs::read_dir(&d).expect("read_dir").filter_map(Result::ok) {
                if e.path().is_dir() {
                    let rel = e.path().strip_prefix(&root).expect("under the root").display().to_string();
                    folders.push(format!("{rel}/"));
                    todo.push(e.path());
                }
            }
        }
    }
    let missing: Vec<&String> = folders.iter().filter(|f| !doc.contains(f.as_str())).collect();
    assert!(missing.is_empty(), "ARCHITECTURE.md does not name {missing:?}");
}
