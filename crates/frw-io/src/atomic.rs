//! Crash-safe output: write to a temporary file beside the target, rename on success.
//!
//! A run that fails, or is killed, leaves the previous file (or none) at the output path,
//! never a truncated one; the temporary file is removed on error (a SIGKILL can leave a
//! hidden `.NAME.*.partial` beside it, never at the path itself).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use tempfile::NamedTempFile;

use crate::error::{Error, Result};

/// A file being written: a buffered temporary that becomes `path` on [`Pending::commit`].
#[derive(Debug)]
pub struct Pending {
    file: BufWriter<NamedTempFile>,
    path: std::path::PathBuf,
}

impl Pending {
    /// Starts writing `path` (its directory must exist and be writable).
    pub fn create(path: &Path) -> Result<Self> {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
        let tmp = tempfile::Builder::new()
            .prefix(&format!(".{name}."))
            .suffix(".partial")
            .tempfile_in(dir)
            .map_err(|e| Error::io("create a file in", dir, e))?;
        Ok(Pending {
            file: BufWriter::with_capacity(1 << 16, tmp),
            path: path.to_path_buf(),
        })
    }

    /// The buffered writer.
    pub fn writer(&mut self) -> &mut BufWriter<NamedTempFile> {
        &mut self.file
    }

    /// The path it will have.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flushes, syncs and renames the file into place.
    pub fn commit(self) -> Result<()> {
        let path = self.path;
        let tmp = self
            .file
            .into_inner()
            .map_err(|e| Error::io("write", &path, e.into_error()))?;
        tmp.as_file()
            .sync_all()
            .map_err(|e| Error::io("write", &path, e))?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // tempfile creates 0600; an output file is an ordinary 0644 file.
            let _ = tmp
                .as_file()
                .set_permissions(std::fs::Permissions::from_mode(0o644));
        }
        tmp.persist(&path)
            .map_err(|e| Error::io("rename into", &path, e.error))?;
        Ok(())
    }

    /// Splits into the raw writer and the target path, for writers that take ownership.
    pub(crate) fn into_parts(self) -> (BufWriter<NamedTempFile>, std::path::PathBuf) {
        (self.file, self.path)
    }

    /// Reassembles after [`Pending::into_parts`].
    pub(crate) fn from_parts(file: BufWriter<NamedTempFile>, path: std::path::PathBuf) -> Self {
        Pending { file, path }
    }
}

/// Writes `path` atomically with `body`.
pub fn write_atomic(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let mut p = Pending::create(path)?;
    body(p.writer()).map_err(|e| Error::io("write", path, e))?;
    p.commit()
}

/// Reads a whole file, refusing one larger than `limit` bytes.
pub fn read_limited(path: &Path, limit: u64) -> Result<Vec<u8>> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io("read", path, e))?;
    if meta.len() > limit {
        return Err(Error::io(
            "read",
            path,
            std::io::Error::other(format!(
                "file is {} bytes, over the limit of {limit} bytes",
                meta.len()
            )),
        ));
    }
    std::fs::read(path).map_err(|e| Error::io("read", path, e))
}

/// `path` read as UTF-8 text of at most `limit` bytes; `what` names it in the error's
/// hint ("save the plan as UTF-8").
pub fn read_text_limited(path: &Path, limit: u64, what: &str) -> Result<String> {
    String::from_utf8(read_limited(path, limit)?).map_err(|_| Error::Scenario {
        path: path.to_path_buf(),
        line: 0,
        column: 0,
        message: "not UTF-8 text".into(),
        hint: Some(format!("save the {what} as UTF-8")),
    })
}

/// Opens a file for reading with a clear error.
pub fn open(path: &Path) -> Result<File> {
    File::open(path).map_err(|e| Error::io("open", path, e))
}
