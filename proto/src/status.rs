//! Mission and job statuses: one enum each, with the one table that gives its spelling (the store,
//! REST and the CLI say `completed`, not `MISSION_STATUS_COMPLETED`) and its wire code.

use crate::v1;

/// Where a mission is in its life.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MissionStatus {
    /// Flying.
    Running,
    /// Every task point served or the horizon reached.
    Completed,
    /// Stopped by an operator.
    Cancelled,
    /// Stopped by an error (the mission's `error` says which).
    Failed,
}

/// Where a job is in its life.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum JobStatus {
    /// Waiting for a worker.
    Queued,
    /// A worker runs it.
    Running,
    /// Ended with its result.
    Succeeded,
    /// Ended with an error.
    Failed,
    /// Stopped by an operator.
    Cancelled,
}

/// Each mission status, its wire code and its name.
const MISSION_STATUSES: [(MissionStatus, v1::MissionStatus, &str); 4] = [
    (MissionStatus::Running, v1::MissionStatus::Running, "running"),
    (MissionStatus::Completed, v1::MissionStatus::Completed, "completed"),
    (MissionStatus::Cancelled, v1::MissionStatus::Cancelled, "cancelled"),
    (MissionStatus::Failed, v1::MissionStatus::Failed, "failed"),
];

/// Each job status, its wire code and its name.
const JOB_STATUSES: [(JobStatus, v1::JobStatus, &str); 5] = [
    (JobStatus::Queued, v1::JobStatus::Queued, "queued"),
    (JobStatus::Running, v1::JobStatus::Running, "running"),
    (JobStatus::Succeeded, v1::JobStatus::Succeeded, "succeeded"),
    (JobStatus::Failed, v1::JobStatus::Failed, "failed"),
    (JobStatus::Cancelled, v1::JobStatus::Cancelled, "cancelled"),
];

/// A status name no table holds (a row written by something else).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown status '{0}'")]
pub struct UnknownStatus(pub String);

impl MissionStatus {
    /// Every status, in the table's order.
    pub const ALL: [MissionStatus; 4] =
        [MissionStatus::Running, MissionStatus::Completed, MissionStatus::Cancelled, MissionStatus::Failed];

    fn row(self) -> (MissionStatus, v1::MissionStatus, &'static str) {
        MISSION_STATUSES[self as usize]
    }

    /// Its name: `running`, `completed`, `cancelled`, `failed`.
    pub fn name(self) -> &'static str {
        self.row().2
    }

    /// The status called `name`.
    pub fn from_name(name: &str) -> Option<MissionStatus> {
        MISSION_STATUSES.iter().find(|(_, _, n)| *n == name).map(|(s, _, _)| *s)
    }

    /// Its wire code.
    pub fn wire(self) -> v1::MissionStatus {
        self.row().1
    }

    /// Whether the mission has ended (nothing changes it any more).
    pub fn is_terminal(self) -> bool {
        self != MissionStatus::Running
    }
}

impl JobStatus {
    /// Every status, in the table's order.
    pub const ALL: [JobStatus; 5] =
        [JobStatus::Queued, JobStatus::Running, JobStatus::Succeeded, JobStatus::Failed, JobStatus::Cancelled];

    fn row(self) -> (JobStatus, v1::JobStatus, &'static str) {
        JOB_STATUSES[self as usize]
    }

    /// Its name: `queued`, `running`, `succeeded`, `failed`, `cancelled`.
    pub fn name(self) -> &'static str {
        self.row().2
    }

    /// The status called `name`.
    pub fn from_name(name: &str) -> Option<JobStatus> {
        JOB_STATUSES.iter().find(|(_, _, n)| *n == name).map(|(s, _, _)| *s)
    }

    /// Its wire code.
    pub fn wire(self) -> v1::JobStatus {
        self.row().1
    }

    /// Whether the job has ended (succeeded, failed or cancelled).
    pub fn is_terminal(self) -> bool {
        matches!(self, JobStatus::Succeeded | JobStatus::Failed | JobStatus::Cancelled)
    }
}

impl TryFrom<String> for MissionStatus {
    type Error = UnknownStatus;

    fn try_from(name: String) -> Result<Self, UnknownStatus> {
        MissionStatus::from_name(&name).ok_or(UnknownStatus(name))
    }
}

impl TryFrom<String> for JobStatus {
    type Error = UnknownStatus;

    fn try_from(name: String) -> Result<Self, UnknownStatus> {
        JobStatus::from_name(&name).ok_or(UnknownStatus(name))
    }
}

/// Statuses read and write as their names (`"completed"`), in REST bodies and the SDKs alike.
macro_rules! by_name {
    ($t:ty) => {
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.pad(self.name())
            }
        }

        impl serde::Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }

        impl<'de> serde::Deserialize<'de> for $t {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let name = String::deserialize(d)?;
                <$t>::try_from(name).map_err(serde::de::Error::custom)
            }
        }
    };
}

by_name!(MissionStatus);
by_name!(JobStatus);

/// A mission status's name (`completed`, not `MISSION_STATUS_COMPLETED`) from its wire code.
pub fn mission_status_name(code: i32) -> &'static str {
    MISSION_STATUSES.iter().find(|(_, w, _)| *w as i32 == code).map_or("unknown", |(_, _, n)| n)
}

/// A job status's name (`succeeded`, not `JOB_STATUS_SUCCEEDED`) from its wire code.
pub fn job_status_name(code: i32) -> &'static str {
    JOB_STATUSES.iter().find(|(_, w, _)| *w as i32 == code).map_or("unknown", |(_, _, n)| n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_status_name_maps_to_its_code_and_back() {
        for s in MissionStatus::ALL {
            assert_eq!(s.row().0, s, "the table is in the enum's order");
            assert_eq!(MissionStatus::from_name(s.name()), Some(s));
            assert_eq!(mission_status_name(s.wire() as i32), s.name());
        }
        for s in JobStatus::ALL {
            assert_eq!(s.row().0, s, "the table is in the enum's order");
            assert_eq!(JobStatus::from_name(s.name()), Some(s));
            assert_eq!(job_status_name(s.wire() as i32), s.name());
        }
        assert_eq!(MissionStatus::try_from("nope".to_string()), Err(UnknownStatus("nope".into())));
        assert_eq!(job_status_name(99), "unknown");
        for s in JobStatus::ALL {
            let json = serde_json::to_string(&s).unwrap();
            assert_eq!(json, format!("\"{}\"", s.name()));
            assert_eq!(serde_json::from_str::<JobStatus>(&json).unwrap(), s);
        }
        // Tables pad a status like any other text.
        assert_eq!(format!("{:<10}|", MissionStatus::Running), "running   |");
        let unknown = serde_json::from_str::<MissionStatus>("\"flying\"").unwrap_err().to_string();
        assert!(unknown.contains("unknown status 'flying'"), "{unknown}");
        assert!(!MissionStatus::Running.is_terminal() && MissionStatus::Failed.is_terminal());
        assert!(!JobStatus::Queued.is_terminal() && !JobStatus::Running.is_terminal());
        assert!(JobStatus::Cancelled.is_terminal());
    }
}
