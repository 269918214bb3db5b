//! Files: atomic writes that never follow a link planted at a temporary or final name, and
//! bounded reads of every input file or stream, so that `/dev/zero` or a huge file given by
//! mistake is refused instead of exhausting memory.

use std::fs::File;
use std::io::{self, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use tempfile::TempPath;

/// The most bytes read from one input file or stream: a preset, an uncertainty, fit's data, a
/// checkpoint, a part of a sweep. Real inputs are far smaller (a preset is a few KiB; a
/// checkpoint, the largest, takes some 310 bytes per member and 130 per generation run, so 64
/// MiB holds a population of about 200,000), and 64 MiB is no burden on memory.
pub const READ_LIMIT: u64 = 64 << 20;

/// Everything `source` holds, up to [`READ_LIMIT`] bytes; a source that holds more (a huge file,
/// `/dev/zero`) is an error saying the limit, after reading one byte past it and no further.
pub fn read_limited(source: impl Read) -> io::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    source.take(READ_LIMIT + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > READ_LIMIT {
        return Err(too_large());
    }
    Ok(bytes)
}

/// The bytes of the file at `path`, within [`READ_LIMIT`]; a regular file known to be larger is
/// refused before any of it is read.
pub fn read_file(path: &Path) -> io::Result<Vec<u8>> {
    let file = File::open(path)?;
    if file
        .metadata()
        .is_ok_and(|m| m.is_file() && m.len() > READ_LIMIT)
    {
        return Err(too_large());
    }
    read_limited(file)
}

fn too_large() -> io::Error {
    io::Error::new(
        io::ErrorKind::FileTooLarge,
        format!(
            "larger than {} MiB, the limit of an input file",
            READ_LIMIT >> 20
        ),
    )
}

/// Writes a file atomically: a temporary file in the same folder, then a rename. Every error
/// names the path, and no temporary file is left behind.
pub fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    let mut file = AtomicFile::create(path)?;
    file.write_all(contents).map_err(|e| file.error(e))?;
    file.commit()
}

/// A file being written atomically: bytes go (buffered) to a temporary file beside the target,
/// [`AtomicFile::commit`] renames it over the target, and dropping it uncommitted (an error, a
/// panic) removes the temporary, so a failed write leaves neither half a file nor a stray one.
///
/// The temporary is created exclusively under an unpredictable name (`.NAME.XXXXXX.tmp`), so a
/// link planted where it will be cannot redirect the write; the rename replaces whatever is at
/// the target, a symbolic link included, and never writes through it.
pub struct AtomicFile {
    path: PathBuf,
    /// The temporary file, until renamed (dropping it removes the file); `None` when writing the
    /// target directly.
    tmp: Option<TempPath>,
    out: BufWriter<File>,
}

impl AtomicFile {
    /// Starts writing `path`, a file the program names (in an output folder): whatever is at
    /// that name (a file, a link, a FIFO) is replaced when the file is committed.
    pub fn create(path: &Path) -> io::Result<Self> {
        let named = |e| name_path(path, e);
        let file_name = path
            .file_name()
            .ok_or_else(|| named(io::Error::other("path has no file name")))?;
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let prefix = format!(".{}.", file_name.to_string_lossy());
        let (file, tmp) = tempfile::Builder::new()
            .prefix(&prefix)
            .suffix(".tmp")
            .make_in(dir, create_new)
            .map_err(named)?
            .into_parts();
        Ok(AtomicFile {
            path: path.into(),
            tmp: Some(tmp),
            out: BufWriter::new(file),
        })
    }

    /// Starts writing `path`, a path the user named (`--trace FILE`). Where it leads, through
    /// any links, to this process's stdout or stderr (`/dev/stdout`, whatever that is), or to
    /// something that is neither a regular file nor a folder (a terminal, a pipe, `/dev/null`),
    /// that is written directly: renaming over a device would replace it. Otherwise it is
    /// [`AtomicFile::create`]: a link to a regular file, or to nothing, is replaced by the new
    /// file and what it pointed at is left untouched (a link may have been planted by another
    /// user; only one to a stream or device is trusted, as writing there cannot replace a file).
    pub fn create_given(path: &Path) -> io::Result<Self> {
        let direct = match own_stream(path) {
            Some(file) => Some(file),
            None => open_special(path).map_err(|e| name_path(path, e))?,
        };
        match direct {
            Some(file) => Ok(AtomicFile {
                path: path.into(),
                tmp: None,
                out: BufWriter::new(file),
            }),
            None => Self::create(path),
        }
    }

    /// The target path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// An I/O error while writing this file, with its path.
    pub fn error(&self, e: io::Error) -> io::Error {
        name_path(&self.path, e)
    }

    /// Flushes the buffer and renames the temporary over the target.
    pub fn commit(mut self) -> io::Result<()> {
        self.finish()?;
        self.rename()
    }

    /// Flushes everything to the temporary file.
    fn finish(&mut self) -> io::Result<()> {
        self.out.flush().map_err(|e| self.error(e))?;
        self.out.get_ref().sync_all().or_else(|e| match self.tmp {
            // Devices and FIFOs may not support fsync; their data is already written.
            None => Ok(()),
            Some(_) => Err(self.error(e)),
        })
    }

    /// Renames the temporary over the target (rename(2): a link there is replaced, not
    /// followed); should that fail, the temporary is removed.
    fn rename(mut self) -> io::Result<()> {
        match self.tmp.take() {
            None => Ok(()),
            Some(tmp) => tmp.persist(&self.path).map_err(|e| self.error(e.error)),
        }
    }
}

/// Creates the temporary file `path`: O_EXCL, so that a file or link already there is an error
/// (and another name is tried), never opened or followed. Its mode is `File::create`'s, 0666 less
/// the umask: the committed file is as readable as any other the user writes.
fn create_new(path: &Path) -> io::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create_new(true);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::mode(&mut options, 0o666);
    options.open(path)
}

/// This process's stdout or stderr (a duplicate of it, keeping its offset and append mode) when
/// `path` leads there (`/dev/stdout`, `/proc/self/fd/2`), even when that is a regular file.
#[cfg(unix)]
fn own_stream(path: &Path) -> Option<File> {
    use std::os::fd::AsFd;
    use std::os::unix::fs::MetadataExt;
    let target = std::fs::metadata(path).ok()?;
    let (stdout, stderr) = (io::stdout(), io::stderr());
    for fd in [stdout.as_fd(), stderr.as_fd()] {
        let Ok(file) = fd.try_clone_to_owned().map(File::from) else {
            continue;
        };
        let same = |m: std::fs::Metadata| m.dev() == target.dev() && m.ino() == target.ino();
        if file.metadata().is_ok_and(same) {
            return Some(file);
        }
    }
    None
}

#[cfg(not(unix))]
fn own_stream(_: &Path) -> Option<File> {
    None
}

/// The file `path` leads to, opened for writing, when it is neither a regular file nor a folder;
/// `None` otherwise. It is opened without truncating, and looked at again once open: should the
/// path have been turned into a regular file meanwhile, nothing was written to that file.
fn open_special(path: &Path) -> io::Result<Option<File>> {
    let special = |m: std::fs::Metadata| !m.is_file() && !m.is_dir();
    if !std::fs::metadata(path).is_ok_and(special) {
        return Ok(None);
    }
    let file = std::fs::OpenOptions::new().write(true).open(path)?;
    Ok(file.metadata().is_ok_and(special).then_some(file))
}

/// Commits files together: all are flushed before any is renamed, so a failure while writing
/// (a full disk) leaves the previous set untouched. Should a rename then fail, the files already
/// renamed are removed too, so the folder never mixes new files with old ones.
pub fn commit_all(mut files: Vec<AtomicFile>) -> io::Result<()> {
    for f in &mut files {
        f.finish()?;
    }
    let mut renamed: Vec<PathBuf> = Vec::new();
    for f in files {
        let path = f.path.clone();
        if let Err(e) = f.rename() {
            for p in &renamed {
                let _ = std::fs::remove_file(p);
            }
            return Err(e);
        }
        renamed.push(path);
    }
    Ok(())
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.out.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }
}

/// The error with the path in its message, keeping its kind.
fn name_path(path: &Path, e: io::Error) -> io::Error {
    io::Error::new(e.kind(), format!("cannot write {}: {e}", path.display()))
}
