//! Files that appear whole or not at all, and survive a crash once written: each is written
//! beside its name (`.<name>.partial`), flushed to the disk (fsync), renamed onto its name, and
//! the folder's entry flushed too. A process killed at any point leaves the old file (or none)
//! or the new one, never a part under the final name; a leftover `.partial` is overwritten by
//! the next write.

use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};

/// Where `path` is written before it is renamed onto its name: beside it, hidden.
pub fn partial_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.partial"))
}

/// A failed step of a durable write: the file it was about, and why.
#[derive(Debug)]
pub struct WriteError {
    pub path: PathBuf,
    pub error: io::Error,
}

impl std::fmt::Display for WriteError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.error)
    }
}

impl std::error::Error for WriteError {}

fn at(path: &Path) -> impl FnOnce(io::Error) -> WriteError + '_ {
    move |error| WriteError { path: path.to_path_buf(), error }
}

/// Gives the complete file at `partial` the name `path`: fsync of the file, rename, fsync of
/// the folder.
pub fn commit(partial: &Path, path: &Path) -> Result<(), WriteError> {
    File::open(partial).and_then(|file| file.sync_all()).map_err(at(partial))?;
    std::fs::rename(partial, path).map_err(at(path))?;
    let folder = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    File::open(folder).and_then(|dir| dir.sync_all()).map_err(at(folder))
}

/// Writes `bytes` to `path` durably, whole or not at all.
pub fn write(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), WriteError> {
    let partial = partial_path(path);
    std::fs::write(&partial, bytes).map_err(at(&partial))?;
    commit(&partial, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_write_replaces_the_file_whole_and_leaves_no_partial() {
        let dir = std::env::temp_dir().join(format!("pulsefarm-durable-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("table.csv");
        write(&path, "a\n1\n").unwrap();
        write(&path, "a\n2\n").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "a\n2\n");
        assert_eq!(partial_path(&path), dir.join(".table.csv.partial"));
        assert!(!partial_path(&path).exists());
        // A folder that is not there is named in the error.
        let missing = dir.join("no-such-folder").join("x.json");
        let error = write(&missing, "{}").unwrap_err();
        assert!(error.to_string().contains("no-such-folder/.x.json.partial"), "{error}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
