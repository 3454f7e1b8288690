//! Atomic file replacement: readers see the old file or the complete new one, never a
//! half-written one (a crash or a full disk mid-write leaves the old file untouched).

use std::io::{BufWriter, Write};
use std::path::Path;

/// Writes `path` by calling `f` on a buffered writer to a new temporary file
/// `<name>.tmp-<random>` in the same folder (same filesystem, so the final rename is
/// atomic) and renaming it over `path`. On any error the temporary file is removed and
/// `path` is left as it was.
///
/// The temporary file is created exclusively (`O_EXCL` through the `tempfile` crate):
/// a link planted at a predictable name cannot redirect the write onto another file.
/// No fsync: this protects against interrupted writes of this process, not against
/// power loss, which is the trade-off wanted for build outputs.
pub fn write_atomic(
    path: &Path,
    f: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut prefix = path.file_name().unwrap_or_default().to_os_string();
    prefix.push(".tmp-");
    // Dropped (and so removed) on every early return.
    let tmp = tempfile::Builder::new().prefix(&prefix).tempfile_in(dir)?;
    let mut w = BufWriter::with_capacity(1 << 16, tmp);
    f(&mut w)?;
    let tmp = w.into_inner().map_err(|e| e.into_error())?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_file_and_cleans_up_on_error() {
        let dir = std::env::temp_dir().join(format!("cpmesh-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("out.txt");
        write_atomic(&p, |w| w.write_all(b"first")).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"first");
        let err = write_atomic(&p, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("boom"))
        });
        assert!(err.is_err());
        // The old contents survive and no temporary file is left behind.
        assert_eq!(std::fs::read(&p).unwrap(), b"first");
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn a_link_planted_at_the_old_temporary_name_is_not_followed() {
        // Before, the temporary file was `<name>.tmp-<pid>`, opened with truncation:
        // a link there sent the write onto the link's target.
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim.txt");
        std::fs::write(&victim, b"precious").unwrap();
        let out = dir.path().join("out.obj");
        let planted = dir
            .path()
            .join(format!("out.obj.tmp-{}", std::process::id()));
        std::os::unix::fs::symlink(&victim, &planted).unwrap();
        write_atomic(&out, |w| w.write_all(b"mesh")).unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
        assert_eq!(std::fs::read(&out).unwrap(), b"mesh");
        // The planted link is left as it was, and no temporary file remains.
        assert!(
            std::fs::symlink_metadata(&planted)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        let mut names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names.len(), 3, "{names:?}");
    }
}
