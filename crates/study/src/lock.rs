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
    probe: LockProbe,
}

/// Whether the lock file a run holds is still the one at its path: a directory removed
/// (and made again by another run), or a lock file deleted, under a running run leaves
/// it holding a lock on a file that is no longer there, so that it must stop writing.
#[derive(Clone, Debug)]
pub(crate) struct LockProbe {
    path: std::path::PathBuf,
    /// (device, inode) of the file the lock is on.
    file: (u64, u64),
}

impl LockProbe {
    /// Whether the lock file at the path is still the one held.
    pub(crate) fn holds(&self) -> bool {
        use std::os::unix::fs::MetadataExt;
        std::fs::metadata(&self.path).is_ok_and(|m| (m.dev(), m.ino()) == self.file)
    }

    /// [`LockProbe::holds`], as an error naming the directory.
    pub(crate) fn check(&self) -> Result<(), StudyError> {
        if self.holds() {
            return Ok(());
        }
        let dir = self.path.parent().unwrap_or(Path::new(".")).to_path_buf();
        Err(StudyError::Replaced { dir })
    }
}

/// Whether a running process holds the lock on `dir`, and its pid as the lock file
/// says; `None` when none does. (Asking takes the lock for an instant when it is free.)
pub(crate) fn holder(dir: &Path) -> Option<Option<String>> {
    let path = dir.join(LOCK);
    let file = std::fs::OpenOptions::new().read(true).write(true).open(&path).ok()?;
    match file.try_lock() {
        Err(std::fs::TryLockError::WouldBlock) => {
            let pid = std::fs::read_to_string(&path).unwrap_or_default().trim().to_string();
            Some((!pid.is_empty()).then_some(pid))
        }
        _ => None,
    }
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
        use std::os::unix::fs::MetadataExt;
        let held = file.metadata().map_err(refuse)?;
        let probe = LockProbe { path, file: (held.dev(), held.ino()) };
        Ok(DirLock { _file: file, probe })
    }

    /// The probe of this lock.
    pub(crate) fn probe(&self) -> LockProbe {
        self.probe.clone()
    }
}
