//! The output folder of a run: locked, staged beside it, swapped in at the end.
//!
//! A run never writes into the output folder `D` itself. It
//! 1. takes the lock `.<D's name>.cpmesh-lock` beside `D` (an OS file lock, released
//!    when the process ends, even by a crash; the lock file is removed again when the
//!    run ends). A second run into the same folder while the first holds it is
//!    **refused** at once (not queued): the user sees which folder is busy instead of
//!    a command that silently waits;
//! 2. puts back what a killed run left: a `.<D>.cpmesh-previous` when `D` is missing is
//!    the previous output moved aside by an interrupted commit and is **restored**;
//!    leftovers that are provably cpmesh's are removed, anything else is left alone;
//! 3. refuses a `D` that exists and is not a cpmesh output folder, or that holds files
//!    its manifest does not list (unless the caller allows replacing them), so nothing
//!    foreign is replaced;
//! 4. writes every file into the staging folder `.<D's name>.cpmesh-staging` beside `D`;
//! 5. on success syncs every staged file and folder to disk and swaps the staging folder
//!    with `D` in one atomic step where the OS has one (`renameat2(RENAME_EXCHANGE)` on
//!    Linux, `renamex_np(RENAME_SWAP)` on macOS); elsewhere (or on a file system that
//!    cannot exchange) `D` is renamed to `.<D>.cpmesh-previous` and the staging folder
//!    to `D`, and a kill between the two is repaired by step 2 of the next run. The
//!    previous output is then removed, its manifest last, so that a removal cut short
//!    is still recognised as cpmesh's;
//! 6. on failure keeps what the failed run did in `<D>.failed` beside `D` (see
//!    [`OutputFolder::keep_failed`]) or removes the staging folder: `D` is as it was.
//!
//! Ownership: a folder is cpmesh's when its `manifest.json` parses as a cpmesh
//! manifest and every file in the folder is listed in it (a partly removed output
//! lists more than it has, which is fine). A staging folder is marked by the file
//! [`STAGING_MARKER`] until its manifest is written.

use std::collections::BTreeSet;
use std::fs::{self, File};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

use crate::names::MANIFEST;

/// Marks a staging folder as cpmesh's while its manifest is not yet written.
const STAGING_MARKER: &str = ".cpmesh-staging";

/// The manifest's `format` starts with this.
pub(crate) const MANIFEST_FORMAT_PREFIX: &str = "cpmesh-manifest/";

/// Why the output folder cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error(
        "{origin}: output folder `{}` is not empty and was not made by cpmesh (it has no cpmesh {MANIFEST}); refusing to replace it; choose another folder (`--out DIR` or `[project] output`) or empty it",
        path.display()
    )]
    Foreign { path: PathBuf, origin: String },
    #[error(
        "{origin}: output folder `{}` holds {} that cpmesh did not write (not listed in its {MANIFEST}): {}; a run replaces the folder as a whole, so these would be deleted; move them elsewhere, or run with `--replace-foreign` to delete them",
        path.display(),
        if files.len() == 1 { "a file".to_string() } else { format!("{} files", files.len()) },
        list_some(files)
    )]
    ForeignFiles {
        path: PathBuf,
        origin: String,
        files: Vec<String>,
    },
    #[error(
        "{origin}: output folder `{}` is a file, not a folder; choose another folder (`--out DIR` or `[project] output`) or move the file",
        path.display()
    )]
    NotAFolder { path: PathBuf, origin: String },
    #[error(
        "{origin}: output folder `{}` is a symbolic link (to `{}`); a run replaces its output folder as a whole and never replaces a link; name the real folder (`--out {}`) or remove the link",
        path.display(),
        to.display(),
        to.display()
    )]
    Symlink {
        path: PathBuf,
        origin: String,
        to: PathBuf,
    },
    #[error(
        "{origin}: output folder `{}`: the symbolic link `{}` on the way to it points to itself (a loop) or to nothing; fix or remove that link",
        path.display(),
        link.display()
    )]
    BrokenLink {
        path: PathBuf,
        origin: String,
        link: PathBuf,
    },
    #[error(
        "{origin}: output folder `{}` does not name a folder of its own (it is a root or ends in `..`); the output folder is replaced as a whole, so give it a name, e.g. `{}`",
        path.display(),
        Path::new(path).join("out").display()
    )]
    NoName { path: PathBuf, origin: String },
    #[error(
        "`{}` ({what}) is a symbolic link; cpmesh never follows links in the entries it keeps beside the output folder; remove the link",
        path.display()
    )]
    PlantedLink { path: PathBuf, what: &'static str },
    #[error(
        "`{}` ({what}) exists but was not made by cpmesh; it is left alone, and the run cannot use the name; rename or remove it",
        path.display()
    )]
    ForeignEntry { path: PathBuf, what: &'static str },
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
    /// The two-step swap failed half way and the previous output could not be put
    /// back; it is kept under `previous`, which the next run restores.
    #[error(
        "output folder `{}`: {source}; the previous output is kept as `{}` and the next run puts it back",
        path.display(),
        previous.display()
    )]
    SwapInterrupted {
        path: PathBuf,
        previous: PathBuf,
        #[source]
        source: io::Error,
    },
}

impl OutputError {
    /// The folder was refused as named (bad usage: exit code 2), as opposed to an
    /// input/output failure while using it.
    pub fn is_refusal(&self) -> bool {
        !matches!(
            self,
            OutputError::Io { .. } | OutputError::SwapInterrupted { .. }
        )
    }

    /// Whatever happened, the output folder still holds what it held before the run.
    pub fn output_untouched(&self) -> bool {
        !matches!(self, OutputError::SwapInterrupted { .. })
    }
}

/// The first few names of a list, and how many more.
fn list_some(names: &[String]) -> String {
    const SHOWN: usize = 5;
    let mut s = names
        .iter()
        .take(SHOWN)
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > SHOWN {
        s += &format!(" and {} more", names.len() - SHOWN);
    }
    s
}

/// How long a held lock is waited for before the output folder is refused as busy.
const LOCK_GRACE: std::time::Duration = std::time::Duration::from_secs(2);

/// The runs of this process that have a staging folder, for [`abandon_runs`]. A
/// commit holds this lock while it swaps, so an interruption either comes before the
/// swap (and the staging folder is removed) or after it (and the output is complete).
static ACTIVE: Mutex<Vec<ActiveRun>> = Mutex::new(Vec::new());

#[derive(Debug)]
struct ActiveRun {
    id: u64,
    target: PathBuf,
    staging: PathBuf,
    lock: PathBuf,
}

fn active() -> MutexGuard<'static, Vec<ActiveRun>> {
    ACTIVE.lock().unwrap_or_else(|e| e.into_inner())
}

/// The runs stopped by [`abandon_runs`]; while this value lives no run of this process
/// can commit, so the caller ends the process while holding it.
#[derive(Debug)]
pub struct Abandoned {
    /// The output folders of the stopped runs (each left as it was before its run).
    pub targets: Vec<PathBuf>,
    _guard: MutexGuard<'static, Vec<ActiveRun>>,
}

/// Stop every run of this process that has not committed (for a signal handler):
/// remove its staging folder and its lock file. Their output folders stay as they were.
/// Call it from a normal thread (it takes a lock and does file I/O), then exit.
pub fn abandon_runs() -> Abandoned {
    let mut guard = active();
    let mut targets = Vec::new();
    for run in guard.drain(..) {
        // The staging folder is ours (created by this process); stage writes never
        // create it again (they create only folders below it), so it stays gone.
        let _ = remove_all(&run.staging);
        let _ = fs::remove_file(&run.lock);
        targets.push(run.target);
    }
    Abandoned {
        targets,
        _guard: guard,
    }
}

/// The held lock of an output folder; its file is removed when the lock is released.
#[derive(Debug)]
struct Lock {
    file: File,
    path: PathBuf,
}

impl Lock {
    /// Take the lock at `path` (created if missing, never through a symbolic link).
    fn acquire(path: &Path, target: &Path) -> Result<Lock, OutputError> {
        let io_err = |source| OutputError::Io {
            path: path.to_path_buf(),
            source,
        };
        // A lock held only for a moment is waited for: a process that another thread
        // of this one forks holds a copy of the lock's descriptor until it execs (the
        // descriptor is close-on-exec), which a run right after a failed one in the
        // same process can meet. A concurrent run holds the lock for its whole run.
        let waited = std::time::Instant::now();
        loop {
            let file = open_no_follow(path).map_err(|e| {
                if is_symlink(path) {
                    OutputError::PlantedLink {
                        path: path.to_path_buf(),
                        what: "the output folder's lock",
                    }
                } else {
                    io_err(e)
                }
            })?;
            match file.try_lock() {
                Ok(()) => {
                    // The holder before us removes the file while holding it; a lock on
                    // a removed (or replaced) file locks nothing: open the new one.
                    if same_file(&file, path) {
                        return Ok(Lock {
                            file,
                            path: path.to_path_buf(),
                        });
                    }
                }
                Err(fs::TryLockError::WouldBlock) if waited.elapsed() < LOCK_GRACE => {
                    std::thread::sleep(std::time::Duration::from_millis(20));
                }
                Err(fs::TryLockError::WouldBlock) => {
                    return Err(OutputError::Busy {
                        path: target.to_path_buf(),
                        lock: path.to_path_buf(),
                    });
                }
                Err(fs::TryLockError::Error(e)) => return Err(io_err(e)),
            }
        }
    }
}

impl Drop for Lock {
    fn drop(&mut self) {
        // Removed while still held, so no other run can hold a lock on this file; a
        // run waiting on it sees it gone and opens a new one (see `acquire`).
        if same_file(&self.file, &self.path) {
            let _ = fs::remove_file(&self.path);
        }
    }
}

/// Open (creating) `path` for writing without following a symbolic link at `path`.
fn open_no_follow(path: &Path) -> io::Result<File> {
    let mut o = File::options();
    o.create(true).truncate(false).write(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        o.custom_flags(rustix::fs::OFlags::NOFOLLOW.bits() as i32);
    }
    #[cfg(not(unix))]
    if is_symlink(path) {
        return Err(io::Error::other("is a symbolic link"));
    }
    o.open(path)
}

/// `file` is what `path` names now (same device and inode).
fn same_file(file: &File, path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (file.metadata(), fs::symlink_metadata(path)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = file;
        path.exists()
    }
}

fn is_symlink(p: &Path) -> bool {
    fs::symlink_metadata(p).is_ok_and(|m| m.file_type().is_symlink())
}

fn exists(p: &Path) -> io::Result<bool> {
    match fs::symlink_metadata(p) {
        Ok(_) => Ok(true),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(e),
    }
}

/// A locked output folder with its staging folder (see the module doc).
#[derive(Debug)]
pub(crate) struct OutputFolder {
    target: PathBuf,
    staging: PathBuf,
    previous: PathBuf,
    failed: PathBuf,
    /// This run's entry in [`ACTIVE`].
    id: u64,
    committed: bool,
    /// Held for the whole run; dropped after the staging folder is cleaned up.
    _lock: Lock,
}

/// Where a test pauses the commit (see `test_hook`): the steps, in order.
pub const COMMIT_STEPS: &[&str] = &[
    "staged",
    "synced",
    "moved-aside",
    "swapped",
    "removing-previous",
    "committed",
];

/// With the `test-hooks` feature, `CPMESH_TEST_PAUSE_AT=<step>` makes the run print
/// `cpmesh-test: paused at <step>` on stderr and sleep, so that a test can kill it
/// there; `CPMESH_TEST_NO_EXCHANGE=1` takes the two-rename fallback of the commit.
/// Without the feature (every build but the tests') both are ignored.
#[cfg(feature = "test-hooks")]
pub(crate) fn test_hook(step: &str) {
    if std::env::var("CPMESH_TEST_PAUSE_AT").is_ok_and(|s| s == step) {
        eprintln!("cpmesh-test: paused at {step}");
        std::thread::sleep(std::time::Duration::from_secs(600));
    }
}
#[cfg(not(feature = "test-hooks"))]
#[inline(always)]
pub(crate) fn test_hook(_step: &str) {}

fn exchange_allowed() -> bool {
    #[cfg(feature = "test-hooks")]
    if std::env::var_os("CPMESH_TEST_NO_EXCHANGE").is_some() {
        return false;
    }
    true
}

impl OutputFolder {
    /// Lock `target`, repair what a killed run left, check that `target` may be
    /// replaced (files not listed in its manifest only if `replace_foreign`), and
    /// create an empty staging folder beside it. `origin` says where the folder was
    /// named (`file:line:col` or `--out`).
    pub(crate) fn open(
        target: &Path,
        origin: &str,
        replace_foreign: bool,
    ) -> Result<Self, OutputError> {
        let io_err = |path: &Path| {
            let path = path.to_path_buf();
            move |source| OutputError::Io { path, source }
        };
        let target = std::path::absolute(target).map_err(io_err(target))?;
        let (Some(parent), Some(name)) = (target.parent(), target.file_name()) else {
            return Err(OutputError::NoName {
                path: target.clone(),
                origin: origin.to_string(),
            });
        };
        let name = name.to_string_lossy();
        if let Err(e) = fs::create_dir_all(parent) {
            return Err(match broken_link_on_the_way(parent) {
                Some(link) => OutputError::BrokenLink {
                    path: target.clone(),
                    origin: origin.to_string(),
                    link,
                },
                None => io_err(parent)(e),
            });
        }
        let beside = |what: &str| parent.join(format!(".{name}.cpmesh-{what}"));
        let lock = Lock::acquire(&beside("lock"), &target)?;
        let staging = beside("staging");
        let previous = beside("previous");
        let failed = parent.join(format!("{name}.failed"));
        recover(&target, &staging, &previous)?;
        check_replaceable(&target, origin, replace_foreign)?;
        fs::create_dir(&staging).map_err(io_err(&staging))?;
        File::create(staging.join(STAGING_MARKER)).map_err(io_err(&staging))?;
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let id = NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        active().push(ActiveRun {
            id,
            target: target.clone(),
            staging: staging.clone(),
            lock: lock.path.clone(),
        });
        Ok(OutputFolder {
            target,
            staging,
            previous,
            failed,
            id,
            committed: false,
            _lock: lock,
        })
    }

    /// Where the stages write.
    pub(crate) fn staging(&self) -> &Path {
        &self.staging
    }

    /// Where a failed run's files are kept (see [`Self::keep_failed`]).
    pub(crate) fn failed_path(&self) -> &Path {
        &self.failed
    }

    /// Take this run out of [`ACTIVE`]; `None` if a signal handler abandoned it.
    fn deactivate(&self, active: &mut Vec<ActiveRun>) -> Option<()> {
        let i = active.iter().position(|r| r.id == self.id)?;
        active.remove(i);
        Some(())
    }

    /// Put the staged files (manifest written) in place of the output folder.
    pub(crate) fn commit(mut self) -> Result<PathBuf, OutputError> {
        let io_err = |path: &Path| {
            let path = path.to_path_buf();
            move |source| OutputError::Io { path, source }
        };
        test_hook("staged");
        // Power loss after the swap must find the new files' contents, not only
        // their names: everything staged reaches the disk before the swap.
        sync_tree(&self.staging).map_err(io_err(&self.staging))?;
        test_hook("synced");
        let mut guard = active();
        if self.deactivate(&mut guard).is_none() {
            return Err(io_err(&self.target)(io::Error::other(
                "the run was interrupted",
            )));
        }
        // The manifest now proves the folder is cpmesh's; the marker must not end up
        // in the output.
        fs::remove_file(self.staging.join(STAGING_MARKER)).map_err(io_err(&self.staging))?;
        let parent = self.target.parent().unwrap_or(Path::new("."));
        let had_target = exists(&self.target).map_err(io_err(&self.target))?;
        // Where the previous output is after the swap.
        let old = if !had_target {
            fs::rename(&self.staging, &self.target).map_err(io_err(&self.target))?;
            None
        } else if exchange_allowed() && exchange(&self.staging, &self.target).is_ok() {
            Some(self.staging.clone())
        } else {
            if exists(&self.previous).map_err(io_err(&self.previous))? {
                // Left alone by `recover` because it is not ours.
                return Err(OutputError::ForeignEntry {
                    path: self.previous.clone(),
                    what: "the name the previous output is moved to while it is replaced",
                });
            }
            fs::rename(&self.target, &self.previous).map_err(io_err(&self.target))?;
            let _ = sync_dir(parent);
            test_hook("moved-aside");
            if let Err(e) = fs::rename(&self.staging, &self.target) {
                // Put the previous output back: a failed run changes nothing.
                if fs::rename(&self.previous, &self.target).is_err() {
                    return Err(OutputError::SwapInterrupted {
                        path: self.target.clone(),
                        previous: self.previous.clone(),
                        source: e,
                    });
                }
                return Err(io_err(&self.target)(e));
            }
            Some(self.previous.clone())
        };
        self.committed = true;
        sync_dir(parent).map_err(io_err(parent))?;
        drop(guard);
        test_hook("swapped");
        if let Some(old) = old {
            remove_output(&old).map_err(io_err(&old))?;
        }
        // A failure kept from an earlier run no longer describes the output.
        if matches!(ownership(&self.failed), Ok(Ownership::Ours)) {
            remove_output(&self.failed).map_err(io_err(&self.failed))?;
        }
        test_hook("committed");
        Ok(self.target.clone())
    }

    /// Keep the staging folder (with the failed run's manifest and log written) as
    /// `<D>.failed` beside the output folder, replacing an earlier failure. `None`
    /// (and the staging folder removed) if that name holds something cpmesh did not
    /// make, or the folder could not be moved.
    pub(crate) fn keep_failed(mut self) -> Option<PathBuf> {
        let mut guard = active();
        self.deactivate(&mut guard)?;
        // Like a commit: the old failure is replaced only if it is provably ours.
        match ownership(&self.failed) {
            Ok(Ownership::Missing) => {}
            Ok(Ownership::Ours | Ownership::Empty) => remove_output(&self.failed).ok()?,
            _ => return None,
        }
        fs::remove_file(self.staging.join(STAGING_MARKER)).ok()?;
        fs::rename(&self.staging, &self.failed).ok()?;
        self.committed = true;
        drop(guard);
        Some(self.failed.clone())
    }
}

impl Drop for OutputFolder {
    fn drop(&mut self) {
        let mut guard = active();
        let _ = self.deactivate(&mut guard);
        if !self.committed {
            let _ = remove_all(&self.staging);
        }
        // `_lock` is dropped after this (fields drop after `drop`), which removes it.
    }
}

/// What [`OutputFolder::open`] would refuse about `target`, found without changing
/// anything (no lock, no folders created, nothing repaired): for `cpmesh check`.
pub(crate) fn check_output_folder(
    target: &Path,
    origin: &str,
    replace_foreign: bool,
) -> Result<(), OutputError> {
    let target = std::path::absolute(target).map_err(|source| OutputError::Io {
        path: target.to_path_buf(),
        source,
    })?;
    let (Some(parent), Some(name)) = (target.parent(), target.file_name()) else {
        return Err(OutputError::NoName {
            path: target.clone(),
            origin: origin.to_string(),
        });
    };
    if let Some(link) = broken_link_on_the_way(parent) {
        return Err(OutputError::BrokenLink {
            path: target.clone(),
            origin: origin.to_string(),
            link,
        });
    }
    let name = name.to_string_lossy();
    for (what, label) in [
        ("lock", "the output folder's lock"),
        ("staging", "the output folder's staging folder"),
    ] {
        let p = parent.join(format!(".{name}.cpmesh-{what}"));
        if is_symlink(&p) {
            return Err(OutputError::PlantedLink {
                path: p,
                what: label,
            });
        }
    }
    check_replaceable(&target, origin, replace_foreign)
}

/// The first symbolic link on the way to `p` that cannot be followed (a loop, or a
/// link to nothing), which `create_dir_all` reports only as "File exists".
fn broken_link_on_the_way(p: &Path) -> Option<PathBuf> {
    p.ancestors()
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .find(|a| is_symlink(a) && fs::metadata(a).is_err())
        .map(Path::to_path_buf)
}

/// Repair what a run killed during its commit left (we hold the lock, so no run is
/// using these): restore a previous output moved aside when the output is missing,
/// remove leftovers that are cpmesh's, refuse on anything else.
fn recover(target: &Path, staging: &Path, previous: &Path) -> Result<(), OutputError> {
    let io_err = |path: &Path| {
        let path = path.to_path_buf();
        move |source| OutputError::Io { path, source }
    };
    for (p, what) in [
        (staging, "the output folder's staging folder"),
        (previous, "the output folder's previous output"),
    ] {
        if is_symlink(p) {
            return Err(OutputError::PlantedLink {
                path: p.to_path_buf(),
                what,
            });
        }
    }
    if !exists(target).map_err(io_err(target))? && is_whole_output(previous) {
        fs::rename(previous, target).map_err(io_err(previous))?;
        eprintln!(
            "note: restored the output folder `{}` from `{}`, where a run that was stopped while replacing it had moved it",
            target.display(),
            previous.display()
        );
    }
    for (p, what) in [
        (staging, "the output folder's staging folder"),
        (previous, "the output folder's previous output"),
    ] {
        match ownership(p).map_err(io_err(p))? {
            Ownership::Missing => {}
            Ownership::Ours | Ownership::Empty | Ownership::Staging => {
                remove_output(p).map_err(io_err(p))?
            }
            // A user's folder that happens to have the name: never deleted. The
            // previous-output name is needed only by the two-rename commit.
            Ownership::NoManifest | Ownership::Unlisted(_) if p == previous => {}
            Ownership::NoManifest | Ownership::Unlisted(_) => {
                return Err(OutputError::ForeignEntry {
                    path: p.to_path_buf(),
                    what,
                });
            }
        }
    }
    Ok(())
}

/// `target` may be replaced: missing, an empty folder, or a folder whose cpmesh
/// manifest lists every file in it (any folder with a cpmesh manifest if
/// `replace_foreign`).
fn check_replaceable(
    target: &Path,
    origin: &str,
    replace_foreign: bool,
) -> Result<(), OutputError> {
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
    if meta.file_type().is_symlink() {
        return Err(OutputError::Symlink {
            path: target.to_path_buf(),
            origin: origin.to_string(),
            to: fs::read_link(target).unwrap_or_default(),
        });
    }
    if !meta.is_dir() {
        return Err(OutputError::NotAFolder {
            path: target.to_path_buf(),
            origin: origin.to_string(),
        });
    }
    let own = ownership(target).map_err(|source| OutputError::Io {
        path: target.to_path_buf(),
        source,
    })?;
    match own {
        Ownership::Missing | Ownership::Empty | Ownership::Ours => Ok(()),
        Ownership::Unlisted(_) if replace_foreign => Ok(()),
        Ownership::Unlisted(files) => Err(OutputError::ForeignFiles {
            path: target.to_path_buf(),
            origin: origin.to_string(),
            files,
        }),
        Ownership::NoManifest | Ownership::Staging => Err(OutputError::Foreign {
            path: target.to_path_buf(),
            origin: origin.to_string(),
        }),
    }
}

/// Who a folder belongs to.
#[derive(Debug, PartialEq)]
enum Ownership {
    Missing,
    /// No files (empty folders at most).
    Empty,
    /// A cpmesh manifest lists every file in it.
    Ours,
    /// A staging folder whose manifest is not written yet.
    Staging,
    /// No cpmesh manifest (or not a folder).
    NoManifest,
    /// A cpmesh manifest, and these files it does not list.
    Unlisted(Vec<String>),
}

/// The files a cpmesh manifest lists (itself included); `None` if `path` is not one.
fn manifest_files(path: &Path) -> Option<BTreeSet<String>> {
    #[derive(serde::Deserialize)]
    struct Listed {
        path: String,
    }
    #[derive(serde::Deserialize)]
    struct Head {
        format: String,
        files: Vec<Listed>,
    }
    let text = fs::read(path).ok()?;
    let head: Head = serde_json::from_slice(&text).ok()?;
    if !head.format.starts_with(MANIFEST_FORMAT_PREFIX) {
        return None;
    }
    let mut files: BTreeSet<String> = head.files.into_iter().map(|f| f.path).collect();
    files.insert(MANIFEST.to_string());
    Some(files)
}

/// `dir` is a cpmesh output with every file its manifest lists (not one whose removal
/// was cut short).
fn is_whole_output(dir: &Path) -> bool {
    matches!(ownership(dir), Ok(Ownership::Ours))
        && manifest_files(&dir.join(MANIFEST))
            .is_some_and(|files| files.iter().all(|f| dir.join(f).is_file()))
}

fn ownership(dir: &Path) -> io::Result<Ownership> {
    let meta = match fs::symlink_metadata(dir) {
        Ok(m) => m,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Ownership::Missing),
        Err(e) => return Err(e),
    };
    if !meta.is_dir() {
        return Ok(Ownership::NoManifest);
    }
    let mut present = Vec::new();
    list_tree(dir, "", &mut present)?;
    // Only empty folders in it: nothing to lose.
    if present.iter().all(|p| p.ends_with('/')) {
        return Ok(Ownership::Empty);
    }
    if exists(&dir.join(STAGING_MARKER))? {
        return Ok(Ownership::Staging);
    }
    let Some(listed) = manifest_files(&dir.join(MANIFEST)) else {
        return Ok(Ownership::NoManifest);
    };
    let unlisted: Vec<String> = present
        .into_iter()
        .filter(|p| match p.strip_suffix('/') {
            // An empty folder is cpmesh's if a listed file was in it.
            Some(d) => !listed.iter().any(|l| l.starts_with(&format!("{d}/"))),
            None => !listed.contains(p),
        })
        .collect();
    Ok(if unlisted.is_empty() {
        Ownership::Ours
    } else {
        Ownership::Unlisted(unlisted)
    })
}

/// Every file (and empty folder, with a trailing `/`) below `dir`, as `a/b.txt`;
/// links are listed, not followed.
fn list_tree(dir: &Path, prefix: &str, out: &mut Vec<String>) -> io::Result<()> {
    let mut entries: Vec<_> = fs::read_dir(dir)?.collect::<Result<_, _>>()?;
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let rel = format!("{prefix}{}", e.file_name().to_string_lossy());
        if e.file_type()?.is_dir() {
            let before = out.len();
            list_tree(&e.path(), &format!("{rel}/"), out)?;
            if out.len() == before {
                out.push(format!("{rel}/"));
            }
        } else {
            out.push(rel);
        }
    }
    Ok(())
}

/// fsync every file and folder below `dir` and `dir` itself.
fn sync_tree(dir: &Path) -> io::Result<()> {
    for e in fs::read_dir(dir)? {
        let e = e?;
        let t = e.file_type()?;
        if t.is_dir() {
            sync_tree(&e.path())?;
        } else if t.is_file() {
            File::open(e.path())?.sync_all()?;
        }
    }
    sync_dir(dir)
}

/// fsync a folder (its entries: names created or renamed in it). A no-op where
/// folders cannot be opened (Windows).
fn sync_dir(dir: &Path) -> io::Result<()> {
    #[cfg(unix)]
    {
        File::open(dir)?.sync_all()
    }
    #[cfg(not(unix))]
    {
        let _ = dir;
        Ok(())
    }
}

/// Swap two folders in one step, where the OS can.
fn exchange(a: &Path, b: &Path) -> io::Result<()> {
    #[cfg(any(target_os = "linux", target_os = "android", target_vendor = "apple"))]
    {
        use rustix::fs::{CWD, RenameFlags, renameat_with};
        renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE).map_err(io::Error::from)
    }
    #[cfg(not(any(target_os = "linux", target_os = "android", target_vendor = "apple")))]
    {
        let _ = (a, b);
        Err(io::Error::from(io::ErrorKind::Unsupported))
    }
}

/// Remove a cpmesh folder, its manifest last: a removal cut short leaves a folder
/// that is still recognised as cpmesh's (its manifest lists more than it has).
fn remove_output(dir: &Path) -> io::Result<()> {
    if !exists(dir)? {
        return Ok(());
    }
    let mut first = true;
    for e in fs::read_dir(dir)? {
        let e = e?;
        if e.file_name() == MANIFEST {
            continue;
        }
        remove_all(&e.path())?;
        if first {
            test_hook("removing-previous");
            first = false;
        }
    }
    remove_all(dir)
}

fn remove_all(p: &Path) -> io::Result<()> {
    match fs::symlink_metadata(p) {
        Ok(m) if m.is_dir() => fs::remove_dir_all(p),
        Ok(_) => fs::remove_file(p),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn manifest(dir: &Path, files: &[&str]) {
        let list: Vec<_> = files
            .iter()
            .map(|f| serde_json::json!({"path": f, "sha256": "", "bytes": 0}))
            .collect();
        fs::write(
            dir.join(MANIFEST),
            serde_json::json!({"format": "cpmesh-manifest/1", "files": list}).to_string(),
        )
        .unwrap();
    }

    #[test]
    fn ownership_needs_every_file_listed() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().join("d");
        assert_eq!(ownership(&d).unwrap(), Ownership::Missing);
        fs::create_dir_all(d.join("a")).unwrap();
        assert_eq!(ownership(&d).unwrap(), Ownership::Empty);
        fs::write(d.join("a/x.txt"), "x").unwrap();
        assert_eq!(ownership(&d).unwrap(), Ownership::NoManifest);
        manifest(&d, &["a/x.txt", "a/gone.txt"]);
        // Listing more than is there (a removal cut short) is still ours.
        assert_eq!(ownership(&d).unwrap(), Ownership::Ours);
        fs::write(d.join("notes.txt"), "mine").unwrap();
        fs::create_dir(d.join("empty")).unwrap();
        assert_eq!(
            ownership(&d).unwrap(),
            Ownership::Unlisted(vec!["empty/".into(), "notes.txt".into()])
        );
        // A manifest that only starts like ours does not count.
        fs::write(d.join(MANIFEST), "{\"format\": \"cpmesh-manifest/1\", ").unwrap();
        assert_eq!(ownership(&d).unwrap(), Ownership::NoManifest);
    }
}
