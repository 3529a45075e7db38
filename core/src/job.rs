//! A job U0 queues and a worker runs: one request type for every kind, parsed (and so
//! validated) once at U0, where a bad spec is refused naming its field, and matched at the
//! worker. On the wire a job stays a kind and its spec's JSON (`POST /jobs`, `SubmitJob`,
//! `JobAssignment`).

use serde::{Deserialize, Serialize};

use crate::eval::{EvalRequest, ReportRequest};
use crate::spec_error::SpecError;
use crate::train::TrainRequest;

/// A job's request: its kind and its spec.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", content = "spec", rename_all = "snake_case")]
pub enum JobRequest {
    /// Evaluate one method on a scenario over seeds (`kestrel eval`).
    Eval(EvalRequest),
    /// The paper's tables and figures (`kestrel report`).
    Report(ReportRequest),
    /// Train a learner (`kestrel train`).
    Train(TrainRequest),
}

/// What a job does; [`JobKind::name`] is how every API spells it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum JobKind {
    /// Evaluate one method on a scenario over seeds (`kestrel eval`).
    Eval,
    /// The paper's tables and figures (`kestrel report`).
    Report,
    /// Train a learner (`kestrel train`).
    Train,
}

impl JobKind {
    /// Every kind.
    pub const ALL: [JobKind; 3] = [JobKind::Eval, JobKind::Report, JobKind::Train];

    /// Its name: `eval`, `report`, `train`.
    pub fn name(self) -> &'static str {
        match self {
            JobKind::Eval => "eval",
            JobKind::Report => "report",
            JobKind::Train => "train",
        }
    }

    /// The kind called `name`, or an error naming the field `kind`.
    pub fn from_name(name: &str) -> Result<JobKind, SpecError> {
        JobKind::ALL.into_iter().find(|k| k.name() == name).ok_or_else(|| {
            let names: Vec<&str> = JobKind::ALL.iter().map(|k| k.name()).collect();
            SpecError::new("kind", format!("unknown job kind '{name}'; choose one of {}", names.join(", ")))
        })
    }
}

impl TryFrom<String> for JobKind {
    type Error = SpecError;

    fn try_from(name: String) -> Result<Self, SpecError> {
        JobKind::from_name(&name)
    }
}

impl std::fmt::Display for JobKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// A kind reads and writes as its name (`"eval"`), in REST bodies as in the store.
impl Serialize for JobKind {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for JobKind {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        JobKind::from_name(&name).map_err(|e| serde::de::Error::custom(e.reason))
    }
}

impl JobRequest {
    /// Parses and validates a job of `kind` from its spec's JSON. An error names the spec's
    /// field as `spec.<path>`.
    pub fn parse(kind: JobKind, spec_json: &str) -> Result<Self, SpecError> {
        let in_spec = |e: SpecError| SpecError::new(format!("spec.{}", e.field), e.reason);
        match kind {
            JobKind::Eval => EvalRequest::from_json(spec_json).map(JobRequest::Eval).map_err(in_spec),
            JobKind::Report => ReportRequest::from_json(spec_json).map(JobRequest::Report).map_err(in_spec),
            JobKind::Train => TrainRequest::from_json(spec_json).map(JobRequest::Train).map_err(in_spec),
        }
    }

    /// Its kind.
    pub fn kind(&self) -> JobKind {
        match self {
            JobRequest::Eval(_) => JobKind::Eval,
            JobRequest::Report(_) => JobKind::Report,
            JobRequest::Train(_) => JobKind::Train,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kind_parses_to_its_request_and_errors_name_the_field() {
        let eval =
            JobRequest::parse(JobKind::Eval, r#"{"scenario":"small","method":"greedy-fine","episodes":2,"seed":1}"#);
        assert_eq!(eval.map(|j| j.kind()), Ok(JobKind::Eval));
        let train = JobRequest::parse(JobKind::Train, r#"{"algo":"maddpg","scenario":"small","episodes":3,"seed":1}"#);
        assert_eq!(train.map(|j| j.kind()), Ok(JobKind::Train));
        assert_eq!(JobRequest::parse(JobKind::Report, "{}").map(|j| j.kind()), Ok(JobKind::Report));
        for kind in JobKind::ALL {
            assert_eq!(JobKind::from_name(kind.name()), Ok(kind));
            assert_eq!(serde_json::to_value(kind).unwrap(), kind.name());
        }
        let bake = serde_json::from_str::<JobKind>(r#""bake""#).unwrap_err().to_string();
        assert!(bake.contains("unknown job kind 'bake'; choose one of eval, report, train"), "{bake}");
        let bad = JobRequest::parse(
            JobKind::Eval,
            r#"{"scenario":"small","method":"greedy-fine","episodes":"two","seed":1}"#,
        );
        assert_eq!(bad.unwrap_err().field, "spec.episodes");
        let unknown = JobKind::from_name("bake").unwrap_err();
        assert_eq!(unknown.field, "kind");
        assert!(unknown.reason.contains("eval, report, train"), "{}", unknown.reason);
    }

    #[test]
    fn a_request_round_trips_through_its_tagged_json() {
        let job = JobRequest::parse(JobKind::Report, r#"{"episodes":3}"#).unwrap();
        let text = serde_json::to_string(&job).unwrap();
        assert!(text.starts_with(r#"{"kind":"report","spec":"#), "{text}");
        assert_eq!(serde_json::from_str::<JobRequest>(&text).unwrap(), job);
    }
}
