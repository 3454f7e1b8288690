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

/// Names at the top of the output folder that the run itself writes.
pub const RESERVED_NAMES: &[&str] = &[MANIFEST, FAILED_LOG, ".cpmesh-staging"];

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
    let top = rel.split('/').next().unwrap_or(rel);
    if RESERVED_NAMES.contains(&top) {
        return Err(format!(
            "uses `{top}`, which is reserved for the run's own files in the output folder ({})",
            RESERVED_NAMES.join(", ")
        ));
    }
    Ok(())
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
            ("run.log", "reserved"),
            ("nul", "device name"),
            ("Con.txt", "device name"),
            ("trailing.", "ends in"),
        ] {
            let e = check_relative_path(bad).unwrap_err();
            assert!(e.contains(says), "{bad:?}: {e}");
        }
    }
}
