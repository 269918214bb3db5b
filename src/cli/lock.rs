//! The lock of an output folder: `optimize`, `sweep`, `fit` and `merge` hold their `--out`
//! from the moment their options are checked to the end of the run, so two runs never write
//! one folder at once (and never leave it holding files of both).
//!
//! The lock is `flock(2)` on a file in the folder ([`LOCK_FILE`]): it dies with its process,
//! however that ends (`kill -9` included), so a crashed run never leaves a folder locked. The file
//! stays in the folder after the run: removing it would race with a run that has just opened it.

use super::InputError;
use crate::model::text::cut;
use anyhow::Context;
use std::fs::File;
use std::io::{self, Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The lock file every output folder holds; it names the last process that held the folder.
pub const LOCK_FILE: &str = ".stickslip.lock";

/// Times the lock is tried when its file keeps being replaced (see [`hold`]).
const ATTEMPTS: usize = 10;

/// An output folder held by this process until the value is dropped.
pub struct FolderLock {
    dir: PathBuf,
    /// The locked file; closing it releases the lock.
    _file: File,
    /// Whether this run made the folder.
    created: bool,
}

/// Holds the output folder `dir` for this run, making it if need be. A folder that another
/// process holds is bad input (exit 2), naming the folder and that process's id.
pub fn hold(dir: &Path) -> anyhow::Result<FolderLock> {
    let created = std::fs::symlink_metadata(dir).is_err();
    let path = dir.join(LOCK_FILE);
    let cannot = || format!("cannot lock {}", path.display());
    for _ in 0..ATTEMPTS {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let mut file = open(&path).with_context(cannot)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => return Err(held(dir, &file).into()),
            Err(std::fs::TryLockError::Error(e)) => return Err(e).with_context(cannot),
        }
        // A run that made a folder and left it empty removes the folder, lock file included
        // (while holding it); a run that opened that file just before then holds a file no
        // longer in the folder, and must try again.
        if is_at(&file, &path) {
            write_pid(&mut file).with_context(cannot)?;
            let dir = dir.to_path_buf();
            return Ok(FolderLock {
                dir,
                _file: file,
                created,
            });
        }
    }
    Err(anyhow::anyhow!(
        "{}: the lock file keeps being replaced",
        cannot()
    ))
}

/// Opens (creating it if missing) the lock file, never through a symbolic link.
fn open(path: &Path) -> anyhow::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true).write(true).create(true).truncate(false);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::custom_flags(&mut options, libc::O_NOFOLLOW);
    options.open(path).map_err(|e| {
        #[cfg(unix)]
        if e.raw_os_error() == Some(libc::ELOOP) {
            let m = format!(
                "{}: is a symbolic link, which stickslip does not follow; remove it",
                path.display()
            );
            return InputError(m).into();
        }
        e.into()
    })
}

/// The refusal of a held folder, naming the process that holds it once it has said.
fn held(dir: &Path, file: &File) -> InputError {
    let who = holder(file).map_or("another stickslip run".into(), |pid| {
        format!("another stickslip run (pid {pid})")
    });
    InputError(format!(
        "--out {}: {who} is writing this folder; wait for it to end or choose another folder",
        cut(&dir.display().to_string())
    ))
}

/// The pid in the lock file. A run writes it just after taking the lock, so a file still empty
/// is read again for a moment.
fn holder(mut file: &File) -> Option<u32> {
    for _ in 0..25 {
        let mut text = String::new();
        let read = file
            .rewind()
            .and_then(|()| file.take(24).read_to_string(&mut text));
        if let Some(pid) = read
            .ok()
            .and_then(|_| text.strip_suffix('\n')?.parse().ok())
        {
            return Some(pid);
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    None
}

/// Writes this process's id into the held lock file, replacing the previous holder's.
fn write_pid(file: &mut File) -> io::Result<()> {
    file.set_len(0)?;
    file.rewind()?;
    file.write_all(format!("{}\n", std::process::id()).as_bytes())
}

/// Whether `path` still names the open `file` (the same inode).
fn is_at(file: &File, path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let (Ok(a), Ok(b)) = (file.metadata(), std::fs::symlink_metadata(path)) else {
            return false;
        };
        a.dev() == b.dev() && a.ino() == b.ino()
    }
    #[cfg(not(unix))]
    {
        let _ = (file, path);
        true
    }
}

impl Drop for FolderLock {
    /// A folder this run made and left empty goes again, as if the run had never started (a
    /// refused or interrupted run writes nothing); the lock is held while its file is removed.
    fn drop(&mut self) {
        if !self.created {
            return;
        }
        let only_lock = std::fs::read_dir(&self.dir).is_ok_and(|entries| {
            entries
                .map(|e| e.map(|e| e.file_name()))
                .all(|name| name.is_ok_and(|n| n == LOCK_FILE))
        });
        if only_lock {
            let _ = std::fs::remove_file(self.dir.join(LOCK_FILE));
            let _ = std::fs::remove_dir(&self.dir);
        }
    }
}
