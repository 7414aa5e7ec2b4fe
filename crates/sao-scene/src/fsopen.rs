//! Opening the files a scene names, each exactly once.
//!
//! Every file is opened with one `open(2)` and everything that is checked
//! afterwards (type, size, identity) is checked on the open handle
//! (`fstat`), never by name again, so a file swapped in between (a FIFO, a
//! device, a symbolic link) cannot be read instead of the file that was
//! checked. On Unix the handle is opened with `O_NONBLOCK` (opening a FIFO
//! returns at once instead of waiting for a writer; the handle is then
//! refused as not a regular file) and, for files beneath a scene's folder,
//! `O_NOFOLLOW` (the last component may not be a link); the folders on the way
//! are checked with `symlink_metadata` before and after the open, and the
//! handle's device and inode must equal those of the link-free path after the
//! open (so a folder swapped for a link while the file was opened is caught).

use std::fs::{File, Metadata};
use std::io::{self, Read};
use std::path::{Path, PathBuf};

/// Whether the last component of a path may be a symbolic link.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Links {
    /// Follow it (a path the user named).
    Follow,
    /// Refuse it (a file the scene names, or a sidecar found beside it).
    Refuse,
}

/// An open regular file and the size `fstat` gave for it.
pub(crate) struct Opened {
    pub file: File,
    pub meta: Metadata,
}

const NOT_REGULAR: &str = "not a regular file (a device, pipe, socket or folder)";
const LINK: &str =
    "is a symbolic link (links are not followed: one could lead outside the scene's folder)";

/// Opens `path` for reading, once: non-blocking, without following a link in
/// its last component when `links` is [`Links::Refuse`], and refused unless
/// the handle is a regular file.
pub(crate) fn open_regular(path: &Path, links: Links) -> io::Result<Opened> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        let mut flags = libc::O_NONBLOCK;
        if links == Links::Refuse {
            flags |= libc::O_NOFOLLOW;
        }
        options.custom_flags(flags);
    }
    #[cfg(not(unix))]
    if links == Links::Refuse
        && std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink())
    {
        return Err(io::Error::new(io::ErrorKind::InvalidInput, LINK));
    }
    let file = options.open(path).map_err(|e| {
        #[cfg(unix)]
        if links == Links::Refuse && e.raw_os_error() == Some(libc::ELOOP) {
            return io::Error::new(io::ErrorKind::InvalidInput, LINK);
        }
        e
    })?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(io::Error::new(io::ErrorKind::InvalidInput, NOT_REGULAR));
    }
    Ok(Opened { file, meta })
}

/// Reads at most `len` bytes from the handle: a file that grows while it is
/// read cannot make us allocate more than the size that was checked.
pub(crate) fn read_at_most(opened: Opened, len: u64) -> io::Result<Vec<u8>> {
    let mut out = Vec::with_capacity(usize::try_from(len).unwrap_or(0));
    opened.file.take(len).read_to_end(&mut out)?;
    Ok(out)
}

/// Opens `root/parts[0]/.../parts[n-1]` once, refusing a symbolic link (or
/// anything but a folder) at every component, and anything but a regular file
/// at the end. `root` is the scene's folder (already resolved). Errors are
/// reasons, for [`crate::SceneError::Uri`].
pub(crate) fn open_beneath(root: &Path, parts: &[&str]) -> Result<Opened, String> {
    let Some((last, folders)) = parts.split_last() else {
        return Err("names no file".into());
    };
    let check_folders = || -> Result<PathBuf, String> {
        let mut at = root.to_path_buf();
        for part in folders {
            at.push(part);
            let meta = std::fs::symlink_metadata(&at).map_err(|e| format!("`{part}`: {e}"))?;
            if meta.file_type().is_symlink() {
                return Err(format!("folder `{part}` {LINK}"));
            }
            if !meta.is_dir() {
                return Err(format!("`{part}` is not a folder"));
            }
        }
        at.push(last);
        Ok(at)
    };
    let path = check_folders()?;
    let opened = open_regular(&path, Links::Refuse).map_err(|e| e.to_string())?;
    // The same checks once more, now that the handle is open: the path is
    // still free of links, and names the very file that was opened.
    let again = check_folders()?;
    let now = std::fs::symlink_metadata(&again).map_err(|e| e.to_string())?;
    if !same_file(&now, &opened.meta) {
        return Err(
            "the file changed while it was opened (a folder on its path was swapped)".into(),
        );
    }
    Ok(opened)
}

#[cfg(unix)]
fn same_file(a: &Metadata, b: &Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    a.dev() == b.dev() && a.ino() == b.ino()
}

#[cfg(not(unix))]
fn same_file(a: &Metadata, b: &Metadata) -> bool {
    a.is_file() && b.is_file() && a.len() == b.len()
}
