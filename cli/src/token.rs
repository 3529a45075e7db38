//! `kestrel token create|list|revoke`: bearer tokens, written straight to U0's database file
//! (whoever can write that file administers U0). A running U0 picks changes up within a second.

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use kestrel_server::tokens::{self, Role};

use crate::output;

/// `kestrel token ...`.
#[derive(Args, Debug)]
pub struct TokenArgs {
    #[command(subcommand)]
    command: TokenCommand,
    /// U0's database: a SQLite file or a `postgres://` URL, as `kestrel serve --db` takes.
    #[arg(long, default_value = "kestrel.db", global = true)]
    db: kestrel_server::Database,
}

#[derive(Subcommand, Debug)]
enum TokenCommand {
    /// Mint a token and print it (the only time it is shown; U0 keeps a hash).
    Create {
        /// viewer (reads every mission and job), operator (creates missions and jobs, reads and
        /// cancels its own), admin (an operator over every mission and job) or worker (the agent
        /// service only).
        #[arg(long)]
        role: String,
        /// Who or what it is for, shown by `token list`.
        #[arg(long)]
        name: String,
        /// Bind the token to this client certificate (PEM; its first certificate): U0 then
        /// accepts it only over TLS from a client presenting it (`serve --tls-client-ca`).
        #[arg(long)]
        cert: Option<std::path::PathBuf>,
    },
    /// List tokens: id, role, name, created, revoked.
    List,
    /// Revoke a token by its id (the part after `kst_`, as `token list` shows it).
    Revoke {
        /// Token id.
        id: String,
    },
}

/// Runs `kestrel token ...`.
pub async fn run(args: TokenArgs) -> Result<()> {
    let cannot_open = || format!("cannot open {}", args.db);
    match args.command {
        TokenCommand::Create { role, name, cert } => {
            let Some(role) = Role::from_name(&role) else {
                let names: Vec<&str> = Role::ALL.iter().map(|r| r.name()).collect();
                bail!("unknown role '{role}'; choose one of {}", names.join(", "));
            };
            if name.trim().is_empty() || kestrel_core::validation::check_text("name", &name, 200).is_err() {
                bail!("--name: give 1 to 200 characters, no control or bidirectional characters");
            }
            let (_, token) = match cert {
                None => tokens::create(&args.db, role, &name).await.with_context(cannot_open)?,
                Some(path) => {
                    let pem =
                        std::fs::read(&path).with_context(|| format!("--cert: cannot read {}", path.display()))?;
                    let der = tokens::first_certificate(&pem)
                        .map_err(|e| anyhow::anyhow!("--cert: {e} in {}", path.display()))?;
                    tokens::create_bound(&args.db, role, &name, &der).await.with_context(cannot_open)?
                }
            };
            output::print(&format!("{token}\n"))
        }
        TokenCommand::List => {
            let mut text = format!(
                "{:<14} {:<9} {:<24} {:<26} {:<26} {}\n",
                "id", "role", "name", "created", "revoked", "certificate"
            );
            for t in tokens::list(&args.db).await.with_context(cannot_open)? {
                // The first 16 hex digits of the bound certificate's SHA-256, enough to tell it.
                let certificate = t.certificate_sha256.as_deref().map_or("-", |c| c.get(..16).unwrap_or(c));
                text += &format!(
                    "{:<14} {:<9} {:<24} {:<26} {:<26} {}\n",
                    t.id,
                    t.role,
                    t.name,
                    t.created_at,
                    t.revoked_at.as_deref().unwrap_or("-"),
                    certificate
                );
            }
            output::print(&text)
        }
        TokenCommand::Revoke { id } => {
            if !tokens::revoke(&args.db, &id).await.with_context(cannot_open)? {
                bail!("no token '{id}' in {}", args.db);
            }
            output::print(&format!("revoked {id}\n"))
        }
    }
}
