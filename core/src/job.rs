//! A job U0 queues and a worker runs: one request type for every kind, parsed (and so
//! validated) once at U0, where a bad spec is refused naming its field, and matched at the
//! worker. On the wire a job stays a kind and its spec's JSON (`POST /jobs`, `SubmitJob`,
//! `JobAssignment`).

use serde::{Deserialize, Serialize};

use crate::eval::{EvalRequest, ReportRequest};
use crate::train::TrainRequest;
use crate::validation::SpecError;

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

impl JobRequest {
    /// Every kind, as the API spells it.
    pub const KINDS: [&'static str; 3] = ["eval", "report", "train"];

    /// Parses and validates a job of `kind` from its spec's JSON. An error names `kind`, or the
    /// spec's field as `spec.<path>`.
    pub fn parse(kind: &str, spec_json: &str) -> Result<Self, SpecError> {
        let in_spec = |e: SpecError| SpecError::new(format!("spec.{}", e.field), e.reason);
        match kind {
            "eval" => EvalRequest::from_json(spec_json).map(JobRequest::Eval).map_err(in_spec),
            "report" => ReportRequest::from_json(spec_json).map(JobRequest::Report).map_err(in_spec),
            "train" => TrainRequest::from_json(spec_json).map(JobRequest::Train).map_err(in_spec),
            other => Err(SpecError::new(
                "kind",
                format!("unknown job kind '{other}'; choose one of {}", Self::KINDS.join(", ")),
            )),
        }
    }

    /// The kind, as the API spells it.
    pub fn kind(&self) -> &'static str {
        match self {
            JobRequest::Eval(_) => "eval",
            JobRequest::Report(_) => "report",
            JobRequest::Train(_) => "train",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kind_parses_to_its_request_and_errors_name_the_field() {
        let eval = JobRequest::parse("eval", r#"{"scenario":"small","method":"greedy-fine","episodes":2,"seed":1}"#);
        assert_eq!(eval.map(|j| j.kind()), Ok("eval"));
        let train = JobRequest::parse("train", r#"{"algo":"maddpg","scenario":"small","episodes":3,"seed":1}"#);
        assert_eq!(train.map(|j| j.kind()), Ok("train"));
        assert_eq!(JobRequest::parse("report", "{}").map(|j| j.kind()), Ok("report"));
        let bad = JobRequest::parse("eval", r#"{"scenario":"small","method":"greedy-fine","episodes":"two","seed":1}"#);
        assert_eq!(bad.unwrap_err().field, "spec.episodes");
        let unknown = JobRequest::parse("bake", "{}").unwrap_err();
        assert_eq!(unknown.field, "kind");
        assert!(unknown.reason.contains("eval, report, train"), "{}", unknown.reason);
    }

    #[test]
    fn a_request_round_trips_through_its_tagged_json() {
        let job = JobRequest::parse("report", r#"{"episodes":3}"#).unwrap();
        let text = serde_json::to_string(&job).unwrap();
        assert!(text.starts_with(r#"{"kind":"report","spec":"#), "{text}");
        assert_eq!(serde_json::from_str::<JobRequest>(&text).unwrap(), job);
    }
}
