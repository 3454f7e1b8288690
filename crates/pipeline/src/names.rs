//! Names inside the output folder: one check for a stage's `dir` (at `cpmesh check`,
//! before any stage runs) and for every file a stage writes (at run time), so that a
//! config `check` accepts never fails on a name after its stages ran; and the names
//! the run itself writes.

/// The manifest's file name inside the output folder.
pub const MANIFEST: &str = "manifest.json";

/// The data dictionary the run writes in every folder that holds a documented
/// table ([`StageContext::write_documented`](crate::StageContext::write_documented)).
pub const DATA_DICTIONARY: &str = "tables.md";

/// The log a failed run keeps in its `<D>.failed` folder.
pub const FAILED_LOG: &str = "run.log";

/// Names at the top of the output folder that the run itself writes: the manifest, a
/// failed run's log, the staging folder, and the model and 3D report written after the
/// last stage (a stage's `dir` of that name would fail only then, after every stage ran).
pub const RESERVED_NAMES: &[&str] = &[
    MANIFEST,
    FAILED_LOG,
    ".cpmesh-staging",
    cpmesh_report::MODEL_GLB,
    cpmesh_report::REPORT_HTML,
];

/// The longest name of one file or folder on the common file systems (ext4, APFS,
/// NTFS, in bytes of UTF-8).
pub const MAX_NAME_BYTES: usize = 255;

/// Characters Windows (and the SMB shares cut sheets often go through) cannot store.
const UNPORTABLE: &[char] = &['<', '>', ':', '"', '|', '?', '*'];

/// Device names Windows reserves, with any extension (`con.txt` too).
const DEVICE_NAMES: &[&str] = &[
    "con", "prn", "aux", "nul", "com1", "com2", "com3", "com4", "com5", "com6", "com7", "com8",
    "com9", "lpt1", "lpt2", "lpt3", "lpt4", "lpt5", "lpt6", "lpt7", "lpt8", "lpt9",
];

/// Why `rel` (`a/b.txt`, `/` separated) cannot name a file or folder inside the output
/// folder, or `Ok`. The message completes "`rel` ...".
pub fn check_relative_path(rel: &str) -> Result<(), String> {
    if rel.is_empty() {
        return Err("is empty".into());
    }
    if let Some(c) = rel.chars().find(|c| c.is_control()) {
        return Err(format!(
            "contains the control character U+{:04X}; use letters, digits, `-`, `_`, `.`",
            c as u32
        ));
    }
    if rel.contains('\\') {
        return Err("contains `\\`; separate folders with `/`".into());
    }
    if let Some(c) = rel.chars().find(|c| UNPORTABLE.contains(c)) {
        return Err(format!(
            "contains `{c}`, which Windows and network shares cannot store in a name"
        ));
    }
    if rel.starts_with('/') {
        return Err("must be a relative path inside the output folder (no root)".into());
    }
    for part in rel.split('/') {
        if part.is_empty() || part == "." || part == ".." {
            return Err(
                "must be a relative path inside the output folder (no `..`, `.` or `//`)".into(),
            );
        }
        if part.len() > MAX_NAME_BYTES {
            return Err(format!(
                "has a name of {} bytes; a file or folder name has at most {MAX_NAME_BYTES}",
                part.len()
            ));
        }
        if part.ends_with(' ') || part.ends_with('.') {
            return Err(format!(
                "has the name `{part}`, which ends in a space or `.` (Windows drops them)"
            ));
        }
        let stem = part.split('.').next().unwrap_or(part).to_ascii_lowercase();
        if DEVICE_NAMES.contains(&stem.as_str()) {
            return Err(format!(
                "has the name `{part}`, a device name that Windows reserves"
            ));
        }
    }
    if rel.split('/').any(|part| part == DATA_DICTIONARY) {
        return Err(format!(
            "uses `{DATA_DICTIONARY}`, the name of the data dictionary cpmesh writes beside the CSV tables of every folder"
        ));
    }
    let top = rel.split('/').next().unwrap_or(rel);
    if RESERVED_NAMES.contains(&top) {
        return Err(format!(
            "uses `{top}`, which is reserved for the run's own files in the output folder ({})",
            RESERVED_NAMES.join(", ")
        ));
    }
    Ok(())
}

/// The entry of `declared` ([`crate::Stage::files`]) that `rel` (relative to the
/// stage's `dir`) falls under: the file itself, or the folder its first part names.
pub(crate) fn declared_entry<'a>(declared: &[&'a str], rel: &str) -> Option<&'a str> {
    let wanted = match rel.split_once('/') {
        Some((folder, _)) => (folder, true),
        None => (rel, false),
    };
    declared
        .iter()
        .copied()
        .find(|e| match e.strip_suffix('/') {
            Some(folder) => wanted == (folder, true),
            None => wanted == (*e, false),
        })
}

/// One stage's place in the output folder, for [`file_clashes`].
pub(crate) struct StageFiles<'a> {
    pub id: &'a str,
    pub dir: Option<&'a str>,
    pub files: Vec<&'a str>,
}

/// Where the declared files of two stages would collide in the output folder: a file
/// of one at a path that another needs as a folder (its `dir`, or a folder it writes
/// into), or the same file written by two stages. Each finding is (index of the stage
/// whose config should change, message). Stages that declare nothing are only
/// checked as folders (their `dir`).
pub(crate) fn file_clashes(stages: &[StageFiles<'_>]) -> Vec<(usize, String)> {
    let join = |dir: Option<&str>, name: &str| match dir {
        Some(d) => format!("{d}/{name}"),
        None => name.to_string(),
    };
    // Every folder some stage needs, with the first stage that needs it.
    let mut folders: Vec<(String, usize)> = Vec::new();
    let need_folder = |path: &str, by: usize, folders: &mut Vec<(String, usize)>| {
        let mut prefix = String::new();
        for part in path.split('/') {
            if !prefix.is_empty() {
                prefix.push('/');
            }
            prefix.push_str(part);
            if !folders.iter().any(|(f, _)| *f == prefix) {
                folders.push((prefix.clone(), by));
            }
        }
    };
    let mut files: Vec<(String, usize)> = Vec::new();
    for (i, s) in stages.iter().enumerate() {
        if let Some(d) = s.dir {
            need_folder(d, i, &mut folders);
        }
        for e in &s.files {
            match e.strip_suffix('/') {
                Some(folder) => need_folder(&join(s.dir, folder), i, &mut folders),
                None => {
                    let path = join(s.dir, e);
                    if let Some((parent, _)) = path.rsplit_once('/') {
                        need_folder(parent, i, &mut folders);
                    }
                    files.push((path, i));
                }
            }
        }
    }
    let mut found = Vec::new();
    for (k, (path, by)) in files.iter().enumerate() {
        if let Some((_, other)) = folders.iter().find(|(f, _)| f == path) {
            // The stage whose `dir` made the folder is the one to move, if it has one.
            let fix = if stages[*other].dir.is_some() {
                *other
            } else {
                *by
            };
            found.push((
                fix,
                format!(
                    "`{path}` would be a file of stage `{}` and a folder of stage `{}`; set a different `dir` on one of them",
                    stages[*by].id, stages[*other].id
                ),
            ));
        }
        if let Some((_, first)) = files[..k].iter().find(|(p, _)| p == path) {
            found.push((
                *by,
                format!(
                    "`{path}` would be written by stage `{}` and by stage `{}`; set `dir = \"...\"` on one of the two stages",
                    stages[*first].id, stages[*by].id
                ),
            ));
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_run_would_fail_on_are_refused() {
        for ok in ["sheets", "a/b", "beams-2", "x.csv", "ünï/ß"] {
            assert_eq!(check_relative_path(ok), Ok(()), "{ok}");
        }
        let long = "x".repeat(MAX_NAME_BYTES + 1);
        let at_limit = "x".repeat(MAX_NAME_BYTES);
        assert_eq!(check_relative_path(&at_limit), Ok(()));
        for (bad, says) in [
            ("", "empty"),
            ("a\0b", "U+0000"),
            ("a\\b", "`\\`"),
            ("a:b", "`:`"),
            ("/abs", "no root"),
            ("a/../b", "no `..`"),
            ("a//b", "`//`"),
            (long.as_str(), "256 bytes"),
            ("manifest.json", "reserved"),
            ("manifest.json/x", "reserved"),
            ("report.html", "reserved"),
            ("model.glb/x", "reserved"),
            ("beams/tables.md", "data dictionary"),
            ("run.log", "reserved"),
            ("nul", "device name"),
            ("Con.txt", "device name"),
            ("trailing.", "ends in"),
        ] {
            let e = check_relative_path(bad).unwrap_err();
            assert!(e.contains(says), "{bad:?}: {e}");
        }
    }

    #[test]
    fn writes_fall_under_their_declared_entry() {
        let declared = ["cut_sheets.pdf", "sheets/"];
        assert_eq!(
            declared_entry(&declared, "cut_sheets.pdf"),
            Some("cut_sheets.pdf")
        );
        assert_eq!(
            declared_entry(&declared, "sheets/sheet_1.dxf"),
            Some("sheets/")
        );
        assert_eq!(
            declared_entry(&declared, "sheets"),
            None,
            "a folder is not a file"
        );
        assert_eq!(declared_entry(&declared, "cut_sheets.pdf/x"), None);
        assert_eq!(declared_entry(&declared, "parts.csv"), None);
    }

    #[test]
    fn clashing_dirs_and_files_are_found_before_running() {
        let sheets = ["cut_sheets.pdf", "sheets/", "parts.csv"];
        let angles = ["angles.csv"];
        let at = |id, dir, files: &[&'static str]| StageFiles {
            id,
            dir,
            files: files.to_vec(),
        };
        // A dir named like a file another stage writes at the top.
        let found = file_clashes(&[
            at("nest", None, &sheets),
            at("angles", Some("parts.csv"), &angles),
        ]);
        assert_eq!(found.len(), 1, "{found:?}");
        assert_eq!(found[0].0, 1, "the stage with the dir is the one to change");
        assert!(
            found[0].1.contains(
                "`parts.csv` would be a file of stage `nest` and a folder of stage `angles`"
            ),
            "{}",
            found[0].1
        );
        // A dir below a file, and a dir into the other's folder that lands on a file.
        let found = file_clashes(&[
            at("nest", None, &sheets),
            at("x", Some("cut_sheets.pdf/a"), &[]),
        ]);
        assert_eq!(found.len(), 1, "{found:?}");
        // The same file twice in one folder.
        let found = file_clashes(&[at("a", Some("r"), &angles), at("b", Some("r"), &angles)]);
        assert_eq!(found.len(), 1, "{found:?}");
        assert!(found[0].1.contains("written by stage `a` and by stage `b`"));
        // Separate folders, and a folder shared by two stages: fine.
        assert!(
            file_clashes(&[at("a", Some("r"), &angles), at("b", Some("s"), &angles)]).is_empty()
        );
        assert!(
            file_clashes(&[at("a", None, &sheets), at("b", Some("sheets"), &angles)]).is_empty()
        );
    }
}
