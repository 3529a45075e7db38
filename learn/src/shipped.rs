//! The policies shipped with Kestrel, embedded in the binary: for each learner and preset scale,
//! `<algo>-<scenario>.safetensors` and the training curve `<algo>-<scenario>.metrics.jsonl`
//! `kestrel report` draws, with the folder's README on how each was trained
//! (`learn/policies/` in the source tree). They are unpacked into the cache on first use
//! ([`kestrel_assets::unpacked`]), so a copied or installed binary flies them too.

use std::path::PathBuf;
use std::sync::OnceLock;

use kestrel_assets::File;

/// One policy and its training curve.
macro_rules! policy {
    ($stem:literal) => {
        [
            (concat!($stem, ".safetensors"), include_bytes!(concat!("../policies/", $stem, ".safetensors")) as &[u8]),
            (
                concat!($stem, ".metrics.jsonl"),
                include_bytes!(concat!("../policies/", $stem, ".metrics.jsonl")) as &[u8],
            ),
        ]
    };
}

/// Every shipped file (a test checks this list against `learn/policies/`).
const FILES: [[File; 2]; 12] = [
    policy!("maddpg-small"),
    policy!("maddpg-medium"),
    policy!("maddpg-paper-default"),
    policy!("iql-small"),
    policy!("iql-medium"),
    policy!("iql-paper-default"),
    policy!("cddpg-small"),
    policy!("cddpg-medium"),
    policy!("cddpg-paper-default"),
    policy!("mappo-small"),
    policy!("mappo-medium"),
    policy!("mappo-paper-default"),
];

/// The folder's README, which says how each policy was trained.
const README: File = ("README.md", include_bytes!("../policies/README.md"));

/// The folder of the shipped policies and their curves, unpacked from the binary on first use.
pub fn dir() -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let files: Vec<File> = FILES.iter().flatten().copied().chain([README]).collect();
        kestrel_assets::unpacked("policies", &files)
    })
    .clone()
}

/// Where the policy shipped for `algo` on `scenario` is: `<algo>-<scenario>.safetensors` in [`dir`].
pub fn policy_path(algo: &str, scenario: &str) -> PathBuf {
    dir().join(format!("{algo}-{scenario}.safetensors"))
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;

    use super::*;

    #[test]
    fn every_file_of_the_source_folder_is_embedded_and_unpacked_byte_for_byte() {
        let source = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("policies");
        let policy_files: BTreeSet<String> = std::fs::read_dir(&source)
            .expect("learn/policies")
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".safetensors") || n.ends_with(".metrics.jsonl"))
            .collect();
        let embedded: BTreeSet<String> = FILES.iter().flatten().map(|(n, _)| n.to_string()).collect();
        assert_eq!(embedded, policy_files, "learn/policies and the embedded list differ");
        let dir = dir();
        for name in embedded.iter().chain([&README.0.to_string()]) {
            let shipped = std::fs::read(dir.join(name)).expect("unpacked");
            assert!(shipped == std::fs::read(source.join(name)).expect("source"), "{name} differs");
        }
        assert_eq!(policy_path("maddpg", "small"), dir.join("maddpg-small.safetensors"));
    }
}
