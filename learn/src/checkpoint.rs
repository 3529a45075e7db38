//! Checkpoint files: named tensors in safetensors, with the run's counters as JSON in the
//! safetensors metadata (`kestrel.state`), written to a temporary name and renamed into place so
//! a crash mid-write leaves the previous checkpoint whole.

use std::collections::HashMap;
use std::path::Path;

use candle_core::{Device, Tensor};

use crate::error::{LearnError, Result};

/// Metadata key holding the JSON state.
const STATE_KEY: &str = "kestrel.state";

fn fail(path: &Path, reason: impl std::fmt::Display) -> LearnError {
    LearnError::Checkpoint { path: path.to_path_buf(), reason: reason.to_string() }
}

/// Write `tensors` and `state` to `path` atomically.
pub(crate) fn write(path: &Path, tensors: &HashMap<String, Tensor>, state: &serde_json::Value) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| fail(path, e))?;
    }
    let mut sorted: Vec<(&String, &Tensor)> = tensors.iter().collect();
    sorted.sort_by(|a, b| a.0.cmp(b.0));
    let metadata = HashMap::from([(STATE_KEY.to_string(), state.to_string())]);
    let tmp = path.with_extension("safetensors.tmp");
    safetensors::serialize_to_file(sorted, Some(metadata), &tmp).map_err(|e| fail(path, e))?;
    std::fs::rename(&tmp, path).map_err(|e| fail(path, e))?;
    Ok(())
}

/// Read a checkpoint written by [`write`].
pub(crate) fn read(path: &Path) -> Result<(HashMap<String, Tensor>, serde_json::Value)> {
    let bytes = std::fs::read(path).map_err(|e| fail(path, e))?;
    let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes).map_err(|e| fail(path, e))?;
    let state = meta
        .metadata()
        .as_ref()
        .and_then(|m| m.get(STATE_KEY))
        .ok_or_else(|| fail(path, format!("no {STATE_KEY} metadata: not a Kestrel checkpoint")))?;
    let state = serde_json::from_str(state).map_err(|e| fail(path, e))?;
    let tensors = candle_core::safetensors::load_buffer(&bytes, &Device::Cpu).map_err(|e| fail(path, e))?;
    Ok((tensors, state))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_checkpoint_round_trips_and_a_foreign_file_is_refused() {
        let dir = std::env::temp_dir().join(format!("kestrel-ckpt-{}", std::process::id()));
        let path = dir.join("a.safetensors");
        let t = Tensor::new(&[1.0f32, 2.0, 3.0], &Device::Cpu).unwrap();
        let state = serde_json::json!({"episode": 7});
        write(&path, &HashMap::from([("w".to_string(), t)]), &state).unwrap();
        let (tensors, back) = read(&path).unwrap();
        assert_eq!(back, state);
        assert_eq!(tensors["w"].to_vec1::<f32>().unwrap(), vec![1.0, 2.0, 3.0]);
        std::fs::write(&path, b"not a checkpoint").unwrap();
        let err = read(&path).unwrap_err().to_string();
        assert!(err.contains("a.safetensors"), "{err}");
        std::fs::remove_dir_all(dir).ok();
    }
}
