//! kestrel-assets: what a relocated binary needs besides itself. The crates that own shipped
//! files (screener's detector, learn's policies) embed them with `include_bytes!`; this crate
//! unpacks such a set, once, into a folder of the cache named by the set's content hash, so the
//! code that reads models and policies from paths keeps doing so, wherever the binary was copied
//! or installed.
//!
//! # Layout
//!
//! - [`cache_dir`]: Kestrel's cache folder (`$KESTREL_CACHE_DIR`, `$XDG_CACHE_HOME/kestrel`,
//!   `~/.cache/kestrel`), also where ONNX Runtime is fetched to.
//! - [`unpacked`]: the folder holding a set of embedded files, written on first use.

use std::io::Write;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

/// One embedded file: its name in the set's folder and its bytes.
pub type File = (&'static str, &'static [u8]);

/// Kestrel's cache folder: `$KESTREL_CACHE_DIR`, else `$XDG_CACHE_HOME/kestrel`, else
/// `~/.cache/kestrel`; `None` when none of the three is set.
pub fn cache_dir() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("KESTREL_CACHE_DIR") {
        return Some(PathBuf::from(p));
    }
    if let Some(p) = std::env::var_os("XDG_CACHE_HOME") {
        return Some(PathBuf::from(p).join("kestrel"));
    }
    std::env::var_os("HOME").map(|home| PathBuf::from(home).join(".cache").join("kestrel"))
}

/// The folder `<cache>/<set>-<hash>/` holding `files`, written the first time a process asks
/// (atomically: a whole folder or none, so processes racing to unpack agree). The hash covers
/// every name and byte, so a binary with other files gets another folder, and an existing folder
/// is used only if every file in it has exactly the embedded bytes. If the cache cannot be written the system's
/// temporary folder is tried; if that fails too the error is logged and the cache path returned,
/// so the reader's own error names the missing file.
pub fn unpacked(set: &str, files: &[File]) -> PathBuf {
    let name = format!("{set}-{}", digest(files));
    let roots: Vec<PathBuf> = cache_dir().into_iter().chain([std::env::temp_dir().join("kestrel")]).collect();
    let mut first_error = None;
    for root in &roots {
        let dir = root.join(&name);
        match unpack_into(root, &dir, files) {
            Ok(()) => return dir,
            Err(e) => {
                first_error.get_or_insert_with(|| format!("{}: {e}", dir.display()));
            }
        }
    }
    let dir = roots[0].join(&name);
    tracing::warn!(error = first_error.as_deref().unwrap_or(""), "cannot unpack the shipped {set}");
    dir
}

/// The first 16 hex digits of SHA-256 over each file's name, length and bytes.
fn digest(files: &[File]) -> String {
    let mut hash = Sha256::new();
    for (name, bytes) in files {
        hash.update(name.as_bytes());
        hash.update([0]);
        hash.update((bytes.len() as u64).to_le_bytes());
        hash.update(bytes);
    }
    hash.finalize().iter().take(8).map(|b| format!("{b:02x}")).collect()
}

/// Whether `dir` holds every file with exactly its bytes (read back and compared: a folder in a
/// shared temporary directory could hold anyone's files of the right length).
fn complete(dir: &Path, files: &[File]) -> bool {
    files.iter().all(|(name, bytes)| std::fs::read(dir.join(name)).is_ok_and(|b| b == *bytes))
}

/// Writes `files` into a fresh sibling of `dir` and renames it into place, unless `dir` is
/// already complete. A complete folder is never removed, so a process reading it while another
/// unpacks is safe; an incomplete one is first renamed aside (atomically), then deleted.
fn unpack_into(root: &Path, dir: &Path, files: &[File]) -> std::io::Result<()> {
    if complete(dir, files) {
        return Ok(());
    }
    create_private_dir(root)?;
    let unique = || {
        let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
        format!("{}-{nanos}", std::process::id())
    };
    let staging = root.join(format!(".unpacking-{}", unique()));
    if let Err(e) = write_all(&staging, files) {
        let _ = std::fs::remove_dir_all(&staging);
        return Err(e);
    }
    for _ in 0..3 {
        if std::fs::rename(&staging, dir).is_ok() {
            return Ok(());
        }
        // Something is there: another process's complete folder (keep it), or a damaged one.
        if complete(dir, files) {
            let _ = std::fs::remove_dir_all(&staging);
            return Ok(());
        }
        let stale = root.join(format!(".stale-{}", unique()));
        if std::fs::rename(dir, &stale).is_ok() {
            let _ = std::fs::remove_dir_all(&stale);
        }
    }
    let _ = std::fs::remove_dir_all(&staging);
    if complete(dir, files) {
        Ok(())
    } else {
        Err(std::io::Error::other(format!("could not put {} in place", dir.display())))
    }
}

/// Creates `root` readable and writable by this user only (it may sit in a shared /tmp).
fn create_private_dir(root: &Path) -> std::io::Result<()> {
    let mut builder = std::fs::DirBuilder::new();
    builder.recursive(true);
    #[cfg(unix)]
    std::os::unix::fs::DirBuilderExt::mode(&mut builder, 0o700);
    builder.create(root)
}

fn write_all(staging: &Path, files: &[File]) -> std::io::Result<()> {
    std::fs::create_dir_all(staging)?;
    for (name, bytes) in files {
        let mut f = std::fs::File::create(staging.join(name))?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const SET: &[File] = &[("a.txt", b"alpha"), ("b.bin", &[0, 1, 2, 3])];

    fn root(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("kestrel-assets-test-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn unpacks_every_file_once_and_repairs_a_damaged_folder() {
        let root = root("unpack");
        let dir = root.join(format!("set-{}", digest(SET)));
        unpack_into(&root, &dir, SET).expect("unpacks");
        assert_eq!(std::fs::read(dir.join("a.txt")).expect("a"), b"alpha");
        assert_eq!(std::fs::read(dir.join("b.bin")).expect("b"), [0, 1, 2, 3]);
        // A file cut short is noticed and the folder written again.
        std::fs::write(dir.join("a.txt"), b"al").expect("damage");
        assert!(!complete(&dir, SET));
        unpack_into(&root, &dir, SET).expect("repairs");
        assert_eq!(std::fs::read(dir.join("a.txt")).expect("a"), b"alpha");
        // No staging folder is left behind.
        let left: Vec<_> = std::fs::read_dir(&root).expect("root").flatten().map(|e| e.file_name()).collect();
        assert_eq!(left.len(), 1, "{left:?}");
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn processes_racing_to_unpack_all_get_a_complete_folder_and_none_is_pulled_away() {
        let root = root("race");
        let dir = root.join(format!("set-{}", digest(SET)));
        let handles: Vec<_> = (0..8)
            .map(|_| {
                let (root, dir) = (root.clone(), dir.clone());
                std::thread::spawn(move || {
                    for _ in 0..20 {
                        unpack_into(&root, &dir, SET).expect("unpacks");
                        // What one racer was told is there stays there while the others go on.
                        assert!(complete(&dir, SET));
                    }
                })
            })
            .collect();
        for h in handles {
            h.join().expect("no racer failed");
        }
        let left: Vec<_> = std::fs::read_dir(&root).expect("root").flatten().map(|e| e.file_name()).collect();
        assert_eq!(left.len(), 1, "{left:?}");
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_file_of_the_right_length_but_other_bytes_is_replaced() {
        let root = root("forged");
        let dir = root.join(format!("set-{}", digest(SET)));
        unpack_into(&root, &dir, SET).expect("unpacks");
        std::fs::write(dir.join("a.txt"), b"ALPHA").expect("forge");
        assert!(!complete(&dir, SET));
        unpack_into(&root, &dir, SET).expect("repairs");
        assert_eq!(std::fs::read(dir.join("a.txt")).expect("a"), b"alpha");
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn another_set_gets_another_folder() {
        assert_ne!(digest(SET), digest(&[("a.txt", b"alphA"), ("b.bin", &[0, 1, 2, 3])]));
        assert_ne!(digest(SET), digest(&[("a.txT", b"alpha"), ("b.bin", &[0, 1, 2, 3])]));
        assert_eq!(digest(SET), digest(SET));
    }
}
