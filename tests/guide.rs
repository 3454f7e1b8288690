//! The README and the user guide cannot rot: every command they show runs here.
//!
//! Each Markdown file (README.md, docs/guide/**/*.md) gets a fresh folder holding a
//! copy of `configs/` and the guide's example files (`docs/guide/examples/*`), with
//! `cpmesh` on the PATH (this package's binary, the real command line). Its fenced
//! blocks run in order in that folder:
//!
//! - ```` ```sh ```` (or `bash`) blocks run line by line in one `sh` (so a later line
//!   sees the files of an earlier one); `cargo run --release -p cpmesh -- ARGS` means
//!   `cpmesh ARGS`. A line must exit 0, or the code its trailing `# exit N` names.
//! - ```` ```toml ```` blocks that are pipeline files (they have `[project]` or
//!   `[[stage]]`) are written to the file their `file=NAME` names (else a numbered
//!   name) and checked with `cpmesh check` (exit 0, or the `exit=N` they name); other
//!   TOML blocks (fragments) must parse as TOML.
//! - `ignore` in the info string (```` ```sh,ignore ````) skips a block: installing,
//!   building, the test suite itself, long runs.
//!
//! Any other language (`text`, `console`, `rust`) is not run.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// README.md and every Markdown file under docs/guide, sorted.
fn documents() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).expect("readable folder") {
            let p = e.expect("readable entry").path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|e| e == "md") {
                out.push(p);
            }
        }
    }
    let mut docs = Vec::new();
    walk(&repo_root().join("docs/guide"), &mut docs);
    docs.sort();
    docs.insert(0, repo_root().join("README.md"));
    docs
}

/// A fenced block: its info string, first line number (1-based, the fence's), body lines.
struct Block {
    info: String,
    line: usize,
    body: Vec<String>,
}

impl Block {
    fn language(&self) -> &str {
        self.info.split([',', ' ']).next().unwrap_or("")
    }

    fn has(&self, flag: &str) -> bool {
        self.info.split([',', ' ']).any(|w| w == flag)
    }

    fn attribute(&self, key: &str) -> Option<&str> {
        self.info
            .split([',', ' '])
            .find_map(|w| w.strip_prefix(key)?.strip_prefix('='))
    }
}

fn blocks(text: &str) -> Vec<Block> {
    let mut out = Vec::new();
    let mut open: Option<Block> = None;
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        match open.as_mut() {
            None => {
                if let Some(info) = trimmed.strip_prefix("```") {
                    open = Some(Block {
                        info: info.trim().to_string(),
                        line: i + 1,
                        body: Vec::new(),
                    });
                }
            }
            Some(b) => {
                if trimmed.starts_with("```") {
                    out.push(open.take().expect("open block"));
                } else {
                    b.body.push(line.to_string());
                }
            }
        }
    }
    assert!(open.is_none(), "a fenced block is never closed");
    out
}

/// The commands of an `sh` block, continuation lines joined: (line number, command,
/// expected exit code).
fn commands(block: &Block) -> Vec<(usize, String, i32)> {
    let mut out = Vec::new();
    let mut pending: Option<(usize, String)> = None;
    for (k, raw) in block.body.iter().enumerate() {
        let number = block.line + 1 + k;
        let (start, mut text) = match pending.take() {
            Some((start, text)) => (start, text + " " + raw.trim()),
            None => (number, raw.trim().to_string()),
        };
        if let Some(head) = text.strip_suffix('\\') {
            pending = Some((start, head.trim_end().to_string()));
            continue;
        }
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let mut expected = 0;
        if let Some(pos) = text.rfind("# exit ") {
            expected = text[pos + 7..]
                .trim()
                .parse()
                .expect("`# exit N` names a number");
            text.truncate(pos);
        }
        let text = match text.strip_prefix("cargo run --release -p cpmesh --") {
            Some(args) => format!("cpmesh{args}"),
            None => text.trim().to_string(),
        };
        assert!(
            !text.starts_with("cargo "),
            "line {start}: `{text}` would build or test the workspace inside a test; mark the block `sh,ignore`"
        );
        out.push((start, text, expected));
    }
    assert!(
        pending.is_none(),
        "line {}: a command ends in `\\`",
        block.line
    );
    out
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("make folder");
    for e in std::fs::read_dir(from).expect("readable folder") {
        let p = e.expect("readable entry").path();
        let target = to.join(p.file_name().expect("a name"));
        if p.is_dir() {
            copy_dir(&p, &target);
        } else {
            std::fs::copy(&p, &target).expect("copy file");
        }
    }
}

/// A fresh folder for one document: configs/, the example files, `cpmesh` on a PATH.
fn workspace_for_document() -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().expect("temp dir");
    copy_dir(&repo_root().join("configs"), &dir.path().join("configs"));
    for e in std::fs::read_dir(repo_root().join("docs/guide/examples")).expect("examples") {
        let p = e.expect("entry").path();
        if p.is_file() {
            std::fs::copy(&p, dir.path().join(p.file_name().expect("name"))).expect("copy");
        }
    }
    let bin = dir.path().join(".bin");
    std::fs::create_dir(&bin).expect("bin folder");
    std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_cpmesh-e2e-cli"), bin.join("cpmesh"))
        .expect("link cpmesh");
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    (dir, path)
}

fn output_of(out: &std::process::Output) -> String {
    format!(
        "--- stdout\n{}--- stderr\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// Runs one document's blocks; returns the number of commands and configs it ran, or
/// the first failure.
fn run_document(doc: &Path) -> Result<usize, String> {
    let name = doc
        .strip_prefix(repo_root())
        .unwrap_or(doc)
        .display()
        .to_string();
    let text = std::fs::read_to_string(doc).expect("readable document");
    let (dir, path) = workspace_for_document();
    let mut ran = 0;
    for (n, block) in blocks(&text).iter().enumerate() {
        if block.has("ignore") {
            continue;
        }
        match block.language() {
            "sh" | "bash" => {
                let mut script = String::from(
                    "guide_expect() { if [ \"$1\" -ne \"$2\" ]; then echo \"guide: $3: exit $1, expected $2\" >&2; exit 1; fi; }\n",
                );
                for (line, command, expected) in commands(block) {
                    script +=
                        &format!("{{ {command}\n}}; guide_expect $? {expected} '{name}:{line}'\n");
                    ran += 1;
                }
                let out = Command::new("sh")
                    .arg("-c")
                    .arg(&script)
                    .current_dir(dir.path())
                    .env("PATH", &path)
                    .output()
                    .expect("run sh");
                if !out.status.success() {
                    return Err(format!(
                        "{name}:{}: the sh block failed\n{}",
                        block.line,
                        output_of(&out)
                    ));
                }
            }
            "toml" => {
                let body = block.body.join("\n") + "\n";
                let is_pipeline = block
                    .body
                    .iter()
                    .any(|l| matches!(l.trim(), "[project]" | "[[stage]]"));
                if !is_pipeline {
                    body.parse::<toml::Table>()
                        .map_err(|e| format!("{name}:{}: not TOML: {e}", block.line))?;
                    ran += 1;
                    continue;
                }
                let file = block
                    .attribute("file")
                    .map_or(format!("guide-block-{n}.toml"), String::from);
                std::fs::write(dir.path().join(&file), &body).expect("write config");
                let expected: i32 = block
                    .attribute("exit")
                    .map_or(0, |c| c.parse().expect("exit=N"));
                let out = Command::new(env!("CARGO_BIN_EXE_cpmesh-e2e-cli"))
                    .arg("check")
                    .arg(&file)
                    .current_dir(dir.path())
                    .output()
                    .expect("run cpmesh check");
                if out.status.code() != Some(expected) {
                    return Err(format!(
                        "{name}:{}: `cpmesh check {file}` exited {:?}, expected {expected}\n{}",
                        block.line,
                        out.status.code(),
                        output_of(&out)
                    ));
                }
                ran += 1;
            }
            _ => {}
        }
    }
    Ok(ran)
}

#[test]
fn readme_and_guide_code_blocks_run() {
    let mut failures = Vec::new();
    let mut readme_ran = 0;
    let mut guide_ran = 0;
    for doc in documents() {
        match run_document(&doc) {
            Ok(n) if doc.ends_with("README.md") && doc.parent() == Some(&repo_root()) => {
                readme_ran += n
            }
            Ok(n) => guide_ran += n,
            Err(e) => failures.push(e),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    // A parser that found nothing would pass everything: the README shows at least its
    // main job, its five-minute config and that config's check and run.
    assert!(readme_ran >= 4, "only {readme_ran} README blocks ran");
    assert!(guide_ran >= 10, "only {guide_ran} guide blocks ran");
}

#[test]
fn readme_is_a_front_door() {
    let text = std::fs::read_to_string(repo_root().join("README.md")).expect("README");
    let lines = text.lines().count();
    // Issue 31: about 250 lines at most; measurements live in docs/notes.
    assert!(lines <= 250, "README.md has {lines} lines (at most 250)");
}

#[test]
fn docs_name_no_path_outside_the_repository() {
    let mut docs = documents();
    let notes = repo_root().join("docs/notes");
    if let Ok(entries) = std::fs::read_dir(&notes) {
        docs.extend(
            entries
                .map(|e| e.expect("entry").path())
                .filter(|p| p.extension().is_some_and(|e| e == "md")),
        );
    }
    for doc in docs {
        let text = std::fs::read_to_string(&doc).expect("readable");
        for (i, line) in text.lines().enumerate() {
            assert!(
                !line.contains("../shared") && !line.contains("/work/shared"),
                "{}:{}: names a path outside the repository: {line}",
                doc.display(),
                i + 1
            );
        }
    }
}
