//! A relocated binary: the kestrel executable copied away from the source tree, run from another
//! folder with an empty cache, still flies the shipped policy and screens with the shipped model
//! (both embedded and unpacked into its cache on first use). `.ci/run` does the same with a
//! `cargo install`ed binary and `kestrel demo`.

use std::process::Command;

use crate::harness::temp_dir;

#[test]
fn a_copied_binary_flies_the_shipped_policy_with_the_shipped_model() {
    let dir = temp_dir("relocated");
    let bin = dir.join("bin").join("kestrel");
    std::fs::create_dir_all(bin.parent().unwrap()).unwrap();
    std::fs::copy(env!("CARGO_BIN_EXE_kestrel"), &bin).unwrap();
    let cache = dir.join("cache");
    let work = dir.join("elsewhere");
    std::fs::create_dir_all(&work).unwrap();
    // The ONNX Runtime library is fetched, not shipped; point at the copy this machine has.
    let runtime = kestrel_screener::runtime::library_path().expect("ONNX Runtime");
    let o = Command::new(&bin)
        .current_dir(&work)
        .env("KESTREL_CACHE_DIR", &cache)
        .env("ORT_DYLIB_PATH", &runtime)
        .args(["eval", "--policy", "maddpg", "--scenario", "small", "--episodes", "1", "--screener", "onnx"])
        .args(["--quiet", "--out", "out"])
        .output()
        .unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{text}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(work.join("out/eval.json")).unwrap()).unwrap();
    assert_eq!(report["screener"], "onnx:kestrelnet-256.onnx", "{report}");
    assert!(report["episodes"][0]["steps"].as_u64().unwrap() > 0, "{report}");
    // Both came out of the binary into the empty cache.
    let unpacked: Vec<String> = std::fs::read_dir(&cache)
        .unwrap()
        .flatten()
        .flat_map(|set| std::fs::read_dir(set.path()).into_iter().flatten().flatten())
        .map(|f| f.file_name().to_string_lossy().into_owned())
        .collect();
    for name in ["maddpg-small.safetensors", "maddpg-small.metrics.jsonl", "kestrelnet-256.onnx"] {
        assert!(unpacked.iter().any(|n| n == name), "{name} not unpacked: {unpacked:?}");
    }
}
