//! Mission and job statuses: the wire enums and the one spelling REST, the store and the CLI
//! use (`completed`, not `MISSION_STATUS_COMPLETED`).

use crate::v1;

/// Mission statuses: the wire enum and the one spelling REST, the store and the CLI use.
const MISSION_STATUSES: [(v1::MissionStatus, &str); 4] = [
    (v1::MissionStatus::Running, "running"),
    (v1::MissionStatus::Completed, "completed"),
    (v1::MissionStatus::Cancelled, "cancelled"),
    (v1::MissionStatus::Failed, "failed"),
];

/// Job statuses: the wire enum and the one spelling REST, the store and the CLI use.
const JOB_STATUSES: [(v1::JobStatus, &str); 5] = [
    (v1::JobStatus::Queued, "queued"),
    (v1::JobStatus::Running, "running"),
    (v1::JobStatus::Succeeded, "succeeded"),
    (v1::JobStatus::Failed, "failed"),
    (v1::JobStatus::Cancelled, "cancelled"),
];

/// The wire code of a mission status named as the store names it (`Unspecified` if unknown).
pub fn mission_status(name: &str) -> v1::MissionStatus {
    MISSION_STATUSES.iter().find(|(_, n)| *n == name).map_or(v1::MissionStatus::Unspecified, |(s, _)| *s)
}

/// A mission status's name (`completed`, not `MISSION_STATUS_COMPLETED`) from its wire code.
pub fn mission_status_name(code: i32) -> &'static str {
    MISSION_STATUSES.iter().find(|(s, _)| *s as i32 == code).map_or("unknown", |(_, n)| n)
}

/// The wire code of a job status named as the store names it (`Unspecified` if unknown).
pub fn job_status(name: &str) -> v1::JobStatus {
    JOB_STATUSES.iter().find(|(_, n)| *n == name).map_or(v1::JobStatus::Unspecified, |(s, _)| *s)
}

/// A job status's name (`succeeded`, not `JOB_STATUS_SUCCEEDED`) from its wire code.
pub fn job_status_name(code: i32) -> &'static str {
    JOB_STATUSES.iter().find(|(s, _)| *s as i32 == code).map_or("unknown", |(_, n)| n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_status_name_maps_to_its_code_and_back() {
        for (code, name) in MISSION_STATUSES {
            assert_eq!(mission_status(name), code);
            assert_eq!(mission_status_name(code as i32), name);
        }
        for (code, name) in JOB_STATUSES {
            assert_eq!(job_status(name), code);
            assert_eq!(job_status_name(code as i32), name);
        }
        assert_eq!(mission_status("nope"), v1::MissionStatus::Unspecified);
        assert_eq!(job_status_name(99), "unknown");
    }
}
