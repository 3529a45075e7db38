//! What a bearer token may do, and the one table that spells each role (stored, typed on the
//! command line, shown in errors).

/// What a token may do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Reads every mission and job (REST GETs, gRPC Get/List/Watch): the read-only grant a
    /// dashboard or an auditor holds.
    Viewer,
    /// Creates missions and jobs, and reads and cancels its own (another's is not found).
    Operator,
    /// The agent service only: registers, opens its session, streams detections and job results.
    Worker,
    /// What an operator does, on every mission and job.
    Admin,
}

impl Role {
    /// Every role, for help texts.
    pub const ALL: [Role; 4] = [Role::Viewer, Role::Operator, Role::Worker, Role::Admin];

    /// The name stored and typed on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Role::Viewer => "viewer",
            Role::Operator => "operator",
            Role::Worker => "worker",
            Role::Admin => "admin",
        }
    }

    /// The role called `name`.
    pub fn from_name(name: &str) -> Option<Role> {
        Role::ALL.into_iter().find(|r| r.name() == name)
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// A role name no table holds.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown role '{0}'")]
pub struct UnknownRole(pub String);

impl TryFrom<String> for Role {
    type Error = UnknownRole;

    fn try_from(name: String) -> Result<Self, UnknownRole> {
        Role::from_name(&name).ok_or(UnknownRole(name))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_role_reads_back_from_its_name() {
        for role in Role::ALL {
            assert_eq!(Role::try_from(role.to_string()), Ok(role));
        }
        assert_eq!(Role::try_from("root".to_string()), Err(UnknownRole("root".into())));
    }
}
