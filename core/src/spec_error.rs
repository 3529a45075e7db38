//! A rejected document: the JSON path of the field at fault and why, for every spec and request
//! the API reads.

/// A rejected mission: the JSON path of the field at fault and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {reason}")]
pub struct SpecError {
    /// Path of the offending field, e.g. `task_points[3].radius`.
    pub field: String,
    /// What is wrong with it.
    pub reason: String,
}

impl SpecError {
    /// Builds an error for `field`.
    pub fn new(field: impl Into<String>, reason: impl Into<String>) -> Self {
        SpecError { field: field.into(), reason: reason.into() }
    }
}

/// Deserialises a JSON document so that a type or shape error names its field's path
/// (`(document)` for the whole), as every request and spec of the API reports them.
pub fn parse_json<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, SpecError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        SpecError::new(if path == "." { "(document)".to_string() } else { path }, e.into_inner().to_string())
    })
}
