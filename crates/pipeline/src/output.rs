//! The output folder of a run: locked, staged beside it, swapped in at the end.
//!
//! A run never writes into the output folder `D` itself. It
//! 1. takes the lock `.<D's name>.cpmesh-lock` beside `D` (an OS file lock, released
//!    when the process ends, even by a crash). A second run into the same folder
//!    while the first holds it is **refused** at once (not queued): the user sees
//!    which folder is busy instead of a command that silently waits;
//! 2. refuses a `D` that exists and is not a cpmesh output folder (a non-empty folder
//!    without a cpmesh `manifest.json`, or a file), so nothing foreign is replaced;
//! 3. writes every file into the staging folder `.<D's name>.cpmesh-staging` beside `D`;
//! 4. on success swaps the staging folder in place of `D` (the previous output is
//!    moved aside, then removed), so `D` holds exactly this run's files; on failure
//!    removes the staging folder, so `D` is as it was.

use std::fs::{self, File};
use std::io::{self, Read};
use std::path::{Path, PathBuf};

use crate::run::MANIFEST;

/// Why the output folder cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error(
        "{origin}: output folder `{}` is not empty and was not made by cpmesh (it has no cpmesh {MANIFEST}); refusing to replace it; choose another folder (`--out DIR` or `[project] output`) or empty it",
        path.display()
    )]
    Foreign { path: PathBuf, origin: String },
    #[error(
        "{origin}: output folder `{}` is a file, not a folder",
        path.display()
    )]
    NotAFolder { path: PathBuf, origin: String },
    #[error(
        "output folder `{}` is in use by another cpmesh run (lock `{}` is held); run again when it has finished",
        path.display(),
        lock.display()
    )]
    Busy { path: PathBuf, lock: PathBuf },
    #[error("output folder `{}`: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: io::Error,
    },
}

/// How long a held lock is waited for before the output folder is refused as busy.
const LOCK_GRACE: std::time::Duration = std::time::Duration::from_secs(2);

/// A locked output folder with its staging folder (see the module doc).
#[derive(Debug)]
pub(crate) struct OutputFolder {
    target: PathBuf,
    staging: PathBuf,
    previous: PathBuf,
    /// Held for the whole run; dropping it releases the lock.
    _lock: File,
    committed: bool,
}

impl OutputFolder {
    /// Lock `target`, check that it may be replaced, and create an empty staging
    /// folder beside it. `origin` says where the folder was named (`file:line:col`).
    pub(crate) fn open(target: &Path, origin: &str) -> Result<Self, OutputError> {
        let io_err = |path: &Path| {
            let path = path.to_path_buf();
            move |source| OutputError::Io { path, source }
        };
        let target = std::path::absolute(target).map_err(io_err(target))?;
        let (Some(parent), Some(name)) = (target.parent(), target.file_name()) else {
            return Err(OutputError::Io {
                path: target.clone(),
                source: io::Error::other("an output folder needs a name (not a root folder)"),
            });
        };
        let name = name.to_string_lossy();
        fs::create_dir_all(parent).map_err(io_err(parent))?;
        let beside = |what: &str| parent.join(format!(".{name}.cpmesh-{what}"));
        let lock_path = beside("lock");
        let lock = File::options()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(io_err(&lock_path))?;
        // A lock held only for a moment is waited for: a process that another thread
        // of this one forks holds a copy of the lock's descriptor until it execs (the
        // descriptor is close-on-exec), which a run right after a failed one in the
        // same process can meet. A concurrent run holds the lock for its whole run.
        let waited = std::time::Instant::now();
        loop {
            match lock.try_lock() {
                Ok(()) => break,
                Err(fs::TryLockError::WouldBlock) if waited.elapsed() < LOCK_GRACE => {
                    std::thread::sleep(std::time::Duration::from_millis(20));
                }
                Err(fs::TryLockError::WouldBlock) => {
                    return Err(OutputError::Busy {
                        path: target.clone(),
                        lock: lock_path,
                    });
                }
                Err(fs::TryLockError::Error(e)) => return Err(io_err(&lock_path)(e)),
            }
        }
        check_replaceable(&target, origin)?;
        let staging = beside("staging");
        let previous = beside("previous");
        // Left by a run that was killed; we hold the lock, so no run is using them.
        for leftover in [&staging, &previous] {
            remove_all(leftover).map_err(io_err(leftover))?;
        }
        fs::create_dir(&staging).map_err(io_err(&staging))?;
        Ok(OutputFolder {
            target,
            staging,
            previous,
            _lock: lock,
            committed: false,
        })
    }

    /// Where the stages write.
    pub(crate) fn staging(&self) -> &Path {
        &self.staging
    }

    /// Put the staged files in place of the output folder.
    pub(crate) fn commit(mut self) -> Result<PathBuf, OutputError> {
        let io_err = |path: &Path| {
            let path = path.to_path_buf();
            move |source| OutputError::Io { path, source }
        };
        let had_previous = match fs::symlink_metadata(&self.target) {
            Ok(_) => {
                fs::rename(&self.target, &self.previous).map_err(io_err(&self.target))?;
                true
            }
            Err(e) if e.kind() == io::ErrorKind::NotFound => false,
            Err(e) => return Err(io_err(&self.target)(e)),
        };
        if let Err(e) = fs::rename(&self.staging, &self.target) {
            if had_previous {
                // Put the previous output back: a failed run changes nothing.
                let _ = fs::rename(&self.previous, &self.target);
            }
            return Err(io_err(&self.target)(e));
        }
        self.committed = true;
        if had_previous {
            remove_all(&self.previous).map_err(io_err(&self.previous))?;
        }
        Ok(self.target.clone())
    }
}

impl Drop for OutputFolder {
    fn drop(&mut self) {
        if !self.committed {
            let _ = remove_all(&self.staging);
        }
    }
}

/// `target` may be replaced: missing, an empty folder, or a folder with a cpmesh manifest.
fn check_replaceable(target: &Path, origin: &str) -> Result<(), OutputError> {
    let meta = match fs::symlink_metadata(target) {
        Ok(m) => m,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(()),
        Err(source) => {
            return Err(OutputError::Io {
                path: target.to_path_buf(),
                source,
            });
        }
    };
    if !meta.is_dir() {
        return Err(OutputError::NotAFolder {
            path: target.to_path_buf(),
            origin: origin.to_string(),
        });
    }
    let empty = fs::read_dir(target)
        .map_err(|source| OutputError::Io {
            path: target.to_path_buf(),
            source,
        })?
        .next()
        .is_none();
    if empty || is_cpmesh_manifest(&target.join(MANIFEST)) {
        Ok(())
    } else {
        Err(OutputError::Foreign {
            path: target.to_path_buf(),
            origin: origin.to_string(),
        })
    }
}

/// The file is a manifest this program wrote (its `format` names cpmesh).
pub(crate) fn is_cpmesh_manifest(path: &Path) -> bool {
    let Ok(mut f) = File::open(path) else {
        return false;
    };
    // The format key is written first; the head of the file is enough.
    let mut head = vec![0u8; 256];
    let n = f.read(&mut head).unwrap_or(0);
    String::from_utf8_lossy(&head[..n])
        .contains(&format!("\"format\": \"{}", MANIFEST_FORMAT_PREFIX))
}

/// The manifest's `format` starts with this.
pub(crate) const MANIFEST_FORMAT_PREFIX: &str = "cpmesh-manifest/";

fn remove_all(p: &Path) -> io::Result<()> {
    match fs::symlink_metadata(p) {
        Ok(m) if m.is_dir() => fs::remove_dir_all(p),
        Ok(_) => fs::remove_file(p),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e),
    }
}
