//! Files written whole or not at all: through a temporary name beside the target, then a
//! rename, so that a reader (or a resumed pipeline that takes a file's existence as a step
//! done) never sees one cut short.

use std::path::{Path, PathBuf};

use anyhow::Context as _;

/// The temporary name for `path`: its own name with `.tmp` appended.
pub fn tmp_path(path: &Path) -> PathBuf {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    PathBuf::from(tmp)
}

/// Writes `bytes` to `path` whole or not at all.
pub fn write_whole(path: &Path, bytes: impl AsRef<[u8]>) -> anyhow::Result<()> {
    let tmp = tmp_path(path);
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))
}

/// Copies `from` to `to` whole or not at all.
pub fn copy_whole(from: &Path, to: &Path) -> anyhow::Result<()> {
    let tmp = tmp_path(to);
    std::fs::copy(from, &tmp)
        .with_context(|| format!("copying {} to {}", from.display(), tmp.display()))?;
    std::fs::rename(&tmp, to).with_context(|| format!("writing {}", to.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_whole_write_replaces_the_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("a.json");
        std::fs::write(&path, "old").expect("write");
        write_whole(&path, "new").expect("write_whole");
        assert_eq!(std::fs::read_to_string(&path).expect("read"), "new");
        assert!(!tmp_path(&path).exists());
        assert!(tmp_path(&path).ends_with("a.json.tmp"));
        // A folder that does not exist is an error, not a panic.
        assert!(write_whole(&dir.path().join("no/such/b.json"), "x").is_err());
    }
}
