//! The lock a run holds on its output directory for as long as it lives: an advisory
//! lock on `DIR/.stickslip.lock`, which the kernel drops when the process ends however
//! it ends, so a kill never leaves a stale lock. The file holds the holder's pid.

use std::io::{Seek, Write};
use std::path::Path;

use crate::error::StudyError;

/// The lock file's name.
const LOCK: &str = ".stickslip.lock";

/// A held lock on a directory (released when dropped).
#[derive(Debug)]
pub(crate) struct DirLock {
    _file: std::fs::File,
}

impl DirLock {
    /// Locks `dir` (creating it), or says which process holds it.
    pub(crate) fn acquire(dir: &Path) -> Result<DirLock, StudyError> {
        let refuse = |source| StudyError::NotWritable { dir: dir.to_path_buf(), source };
        std::fs::create_dir_all(dir).map_err(refuse)?;
        let path = dir.join(LOCK);
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(refuse)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let holder = std::fs::read_to_string(&path).unwrap_or_default();
                let holder = holder.trim();
                return Err(StudyError::InUse {
                    dir: dir.to_path_buf(),
                    pid: (!holder.is_empty()).then(|| holder.to_string()),
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(refuse(e)),
        }
        file.set_len(0).map_err(refuse)?;
        file.seek(std::io::SeekFrom::Start(0)).map_err(refuse)?;
        write!(file, "{}", std::process::id()).map_err(refuse)?;
        file.flush().map_err(refuse)?;
        Ok(DirLock { _file: file })
    }
}
