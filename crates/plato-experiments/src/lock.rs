//! Advisory locks on an output folder, so that two runs started on one
//! folder (on one machine or on a shared file system) do not write into
//! each other's files.
//!
//! * A run without a shard, and a merge, hold the folder's lock file
//!   ([`LOCK_FILE`]) exclusively.
//! * A shard holds it shared (the shards of a sweep work side by side) and
//!   its own lock file (`run.shard-K-of-N.lock`) exclusively (the same shard
//!   twice is refused).
//!
//! Whoever takes a lock exclusively writes its holder (role, pid, host,
//! start time, command line) into that lock file, so that a refusal names
//! the holder. The locks are `flock`-style ([`File::try_lock`]): released
//! when the holder's process ends, however it ends. Lock files are never
//! deleted (deleting a lock file while someone holds it would let a third
//! process lock a new file of the same name).

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use crate::error::ExperimentError;
use crate::layout::{LOCK_FILE, shard_lock_name};
use crate::shard::Shard;

/// Locks held for as long as the value lives (closing the files releases
/// them).
#[derive(Debug)]
pub(crate) struct FolderLock {
    _folder: File,
    _shard: Option<File>,
}

/// Takes the folder lock of `dir` (which must exist) exclusively, for a run
/// (`role` "run") or a merge (`role` "merge").
///
/// # Errors
/// [`ExperimentError::Locked`] naming the holders if the folder is in use;
/// [`ExperimentError::Io`] if the lock file cannot be opened or locked.
pub(crate) fn lock_exclusive(dir: &Path, role: &str) -> Result<FolderLock, ExperimentError> {
    let path = dir.join(LOCK_FILE);
    let mut file = open(&path)?;
    match file.try_lock() {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => {
            let holders = describe_holders(dir, &path)?;
            return Err(refused(dir, role, &holders));
        }
        Err(TryLockError::Error(e)) => return Err(lock_error(&path, e)),
    }
    write_holder(&mut file, &path, role)?;
    Ok(FolderLock {
        _folder: file,
        _shard: None,
    })
}

/// Takes the folder lock of `dir` shared and `shard`'s own lock
/// exclusively.
///
/// # Errors
/// [`ExperimentError::Locked`] naming the holder if a run or a merge holds
/// the folder or another process runs the same shard;
/// [`ExperimentError::Io`] if a lock file cannot be opened or locked.
pub(crate) fn lock_shard(dir: &Path, shard: Shard) -> Result<FolderLock, ExperimentError> {
    let role = format!("shard {shard}");
    let path = dir.join(LOCK_FILE);
    let folder = open(&path)?;
    match folder.try_lock_shared() {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => {
            return Err(refused(dir, &role, &read_holder(&path)));
        }
        Err(TryLockError::Error(e)) => return Err(lock_error(&path, e)),
    }
    let shard_path = dir.join(shard_lock_name(&shard.tag()));
    let mut own = open(&shard_path)?;
    match own.try_lock() {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => {
            return Err(refused(dir, &role, &read_holder(&shard_path)));
        }
        Err(TryLockError::Error(e)) => return Err(lock_error(&shard_path, e)),
    }
    write_holder(&mut own, &shard_path, &role)?;
    Ok(FolderLock {
        _folder: folder,
        _shard: Some(own),
    })
}

/// Opens (creating it if needed, never truncating it) a lock file.
fn open(path: &Path) -> Result<File, ExperimentError> {
    OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(|e| ExperimentError::io(path, e))
}

fn lock_error(path: &Path, e: std::io::Error) -> ExperimentError {
    ExperimentError::io(
        path,
        format!(
            "cannot lock ({e}); the output folder must be on a file system with file locks \
             (flock, e.g. local disks and NFS with locking; Lustre needs the `flock` mount option)"
        ),
    )
}

fn refused(dir: &Path, role: &str, holders: &str) -> ExperimentError {
    ExperimentError::Locked {
        folder: dir.to_path_buf(),
        message: format!(
            "refusing to start this {role}: the folder is in use by {holders}; wait until it \
             ends (or stop it), or choose another output folder (--out)"
        ),
    }
}

/// Who holds the folder lock at `path` that an exclusive lock could not
/// get: the run or merge written in it, or, if the lock is shared, the
/// shards holding their own lock files.
fn describe_holders(dir: &Path, path: &Path) -> Result<String, ExperimentError> {
    let probe = open(path)?;
    let shared = match probe.try_lock_shared() {
        Ok(()) => true,
        Err(TryLockError::WouldBlock) => false,
        Err(TryLockError::Error(e)) => return Err(lock_error(path, e)),
    };
    drop(probe);
    if !shared {
        return Ok(read_holder(path));
    }
    let mut shards = Vec::new();
    for p in shard_lock_files(dir)? {
        let f = open(&p)?;
        if let Err(TryLockError::WouldBlock) = f.try_lock() {
            shards.push(read_holder(&p));
        }
    }
    Ok(match shards.len() {
        0 => "the shards of a sweep (they hold the folder lock shared)".to_string(),
        1 => format!("the shards of a sweep: {}", shards[0]),
        n => format!("the shards of a sweep ({n} running): {}", shards.join("; ")),
    })
}

/// The shard lock files in `dir`, sorted.
fn shard_lock_files(dir: &Path) -> Result<Vec<PathBuf>, ExperimentError> {
    let entries = std::fs::read_dir(dir).map_err(|e| ExperimentError::io(dir, e))?;
    let mut out = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| ExperimentError::io(dir, e))?;
        let name = entry.file_name().to_string_lossy().to_string();
        if name.starts_with("run.shard-") && name.ends_with(".lock") {
            out.push(entry.path());
        }
    }
    out.sort();
    Ok(out)
}

/// Writes this process as the holder into the lock file it holds.
fn write_holder(file: &mut File, path: &Path, role: &str) -> Result<(), ExperimentError> {
    let text = holder_text(role);
    file.set_len(0)
        .and_then(|_| file.write_all(text.as_bytes()))
        .and_then(|_| file.flush())
        .map_err(|e| ExperimentError::io(path, e))
}

/// The holder record of this process: `key: value` lines.
fn holder_text(role: &str) -> String {
    let host = std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "unknown".to_string());
    let command: Vec<String> = std::env::args_os()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    format!(
        "role: {role}\npid: {}\nhost: {host}\nstarted: {}\ncommand: {}\n",
        std::process::id(),
        utc_now(),
        command.join(" ")
    )
}

/// The holder named in the lock file at `path`, in one line.
fn read_holder(path: &Path) -> String {
    let mut text = String::new();
    let read = File::open(path).and_then(|mut f| f.read_to_string(&mut text));
    let field = |key: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(key)?.strip_prefix(": "))
            .map(str::trim)
    };
    match (read, field("role"), field("pid"), field("host")) {
        (Ok(_), Some(role), Some(pid), Some(host)) => format!(
            "a {role} (pid {pid} on host {host}, started {}, command `{}`; see {})",
            field("started").unwrap_or("at an unknown time"),
            field("command").unwrap_or(""),
            path.display()
        ),
        _ => format!(
            "another process (its lock file {} does not name it yet)",
            path.display()
        ),
    }
}

/// The current time in UTC, `YYYY-MM-DDTHH:MM:SSZ`.
fn utc_now() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let (days, rest) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rest / 3600,
        rest / 60 % 60,
        rest % 60
    )
}

/// The proleptic Gregorian date of `days` since 1970-01-01 (H. Hinnant's
/// algorithm).
fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    use super::civil_from_days;

    #[test]
    fn dates_of_known_days() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
        assert_eq!(civil_from_days(19_782), (2024, 2, 29));
        assert_eq!(civil_from_days(20_454), (2026, 1, 1));
    }
}
