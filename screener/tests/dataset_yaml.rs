//! The data set's `data.yaml` read the way Ultralytics' `check_det_dataset` reads it, from a
//! working directory other than the data set's: the root is `path` when given (a relative one
//! taken from the working directory, as Ultralytics takes it), else the YAML file's folder, and
//! `train` / `val` hang below the root.

use std::path::{Path, PathBuf};

use kestrel_screener::dataset::{self, DatasetSpec};

/// A top-level key's value in `text`, a double-quoted scalar unescaped or a plain one trimmed.
fn value(text: &str, key: &str) -> Option<String> {
    let line = text.lines().find_map(|l| l.strip_prefix(&format!("{key}:")))?.trim();
    match line.strip_prefix('"').and_then(|l| l.strip_suffix('"')) {
        Some(quoted) => Some(quoted.replace("\\\"", "\"").replace("\\\\", "\\")),
        None => Some(line.to_string()),
    }
}

/// Ultralytics' dataset root for `yaml` read from `cwd`.
fn ultralytics_root(yaml: &Path, text: &str, cwd: &Path) -> PathBuf {
    match value(text, "path") {
        Some(p) if Path::new(&p).is_absolute() => PathBuf::from(p),
        Some(p) => cwd.join(p),
        None => yaml.parent().expect("a folder").to_path_buf(),
    }
}

#[test]
fn data_yaml_finds_its_images_from_any_working_directory() {
    let out = std::env::temp_dir().join(format!("kestrel-dataset-yaml-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let spec = DatasetSpec { images: 10, size: 64, ..DatasetSpec::default() };
    dataset::write(&spec, &out, 1, &|| {}).expect("the data set is written");
    let yaml = out.join("data.yaml");
    let text = std::fs::read_to_string(&yaml).expect("data.yaml");
    let elsewhere = std::env::temp_dir();
    let root = ultralytics_root(&yaml, &text, &elsewhere);
    for split in ["train", "val"] {
        let dir = root.join(value(&text, split).expect("a split"));
        assert!(dir.is_dir(), "{split} resolves to {} from {}:\n{text}", dir.display(), elsewhere.display());
        assert_eq!(dir.canonicalize().unwrap(), out.join("images").join(split).canonicalize().unwrap());
    }
    let _ = std::fs::remove_dir_all(&out);
}
