//! `kestrel serve --config FILE` and `kestrel worker --config FILE`: a TOML file of the same
//! settings as the flags, one key per flag (`max-body-bytes = 4194304`, `_` or `-` alike), so a
//! deployment keeps its settings in one file. Flags on the command line override the file: its
//! settings go in before them, and the two subcommands let a later value of an option override an
//! earlier one.

use std::ffi::OsString;
use std::path::Path;

use anyhow::{Context, Result, bail};

/// The subcommands that take `--config`.
const WITH_CONFIG: [&str; 2] = ["serve", "worker"];

/// `args` with the settings of a `--config FILE` given to `serve` or `worker` inserted right
/// after the subcommand; other command lines come back as they are. `known` lists the
/// subcommand's long flags, so an unknown key is refused naming the file and the key.
pub fn expand(args: Vec<OsString>, known: impl Fn(&str) -> Option<Vec<(String, bool)>>) -> Result<Vec<OsString>> {
    let Some(at) = args.iter().position(|a| a.to_str().is_some_and(|a| WITH_CONFIG.contains(&a))) else {
        return Ok(args);
    };
    let subcommand = args[at].to_string_lossy().to_string();
    let mut path = None;
    for (i, a) in args.iter().enumerate().skip(at + 1) {
        let a = a.to_string_lossy();
        if let Some(p) = a.strip_prefix("--config=") {
            path = Some(p.to_string());
        } else if a == "--config" {
            path = args.get(i + 1).map(|p| p.to_string_lossy().to_string());
        }
    }
    let Some(path) = path else { return Ok(args) };
    let flags = known(&subcommand).unwrap_or_default();
    let settings = settings(Path::new(&path), &subcommand, &flags)?;
    let mut out = args[..=at].to_vec();
    out.extend(settings.into_iter().map(OsString::from));
    out.extend(args[at + 1..].iter().cloned());
    Ok(out)
}

/// The flags a config file stands for, in file order. `flags`: each long flag of the
/// subcommand and whether it takes a value.
fn settings(path: &Path, subcommand: &str, flags: &[(String, bool)]) -> Result<Vec<String>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("--config: cannot read {}", path.display()))?;
    let table: toml::Table =
        toml::from_str(&text).with_context(|| format!("--config: {} is not TOML", path.display()))?;
    let mut out = Vec::new();
    for (key, value) in table {
        let flag = key.replace('_', "-");
        let Some((_, takes_value)) = flags.iter().find(|(f, _)| *f == flag && flag != "config") else {
            let names: Vec<&str> = flags.iter().map(|(f, _)| f.as_str()).filter(|f| *f != "config").collect();
            bail!("{}: unknown key '{key}' for `kestrel {subcommand}`; known: {}", path.display(), names.join(", "));
        };
        let bad = |what: &str| anyhow::anyhow!("{}: '{key}' must be {what}", path.display());
        match (value, takes_value) {
            (toml::Value::Boolean(on), false) => {
                if on {
                    out.push(format!("--{flag}"));
                }
            }
            (_, false) => return Err(bad("true or false")),
            (toml::Value::String(s), true) => out.extend([format!("--{flag}"), s]),
            (toml::Value::Integer(n), true) => out.extend([format!("--{flag}"), n.to_string()]),
            (toml::Value::Float(x), true) => out.extend([format!("--{flag}"), x.to_string()]),
            (toml::Value::Boolean(b), true) => out.extend([format!("--{flag}"), b.to_string()]),
            (_, true) => return Err(bad("a string, a number or a boolean")),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn known(sub: &str) -> Option<Vec<(String, bool)>> {
        (sub == "serve").then(|| vec![("http".into(), true), ("snapshot-every".into(), true), ("config".into(), true)])
    }

    fn os(args: &[&str]) -> Vec<OsString> {
        args.iter().map(OsString::from).collect()
    }

    #[test]
    fn a_config_file_goes_before_the_flags_that_override_it() {
        let dir = std::env::temp_dir().join(format!("kestrel-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("u0.toml");
        std::fs::write(&file, "http = \"127.0.0.1:9000\"\nsnapshot_every = 7\n").unwrap();
        let f = file.to_str().unwrap();
        let got = expand(os(&["kestrel", "serve", "--config", f, "--http", "127.0.0.1:1"]), known).unwrap();
        let want = ["kestrel", "serve", "--http", "127.0.0.1:9000", "--snapshot-every", "7", "--config", f];
        assert_eq!(got[..8], os(&want)[..], "{got:?}");
        assert_eq!(got[8..], os(&["--http", "127.0.0.1:1"])[..]);
        std::fs::write(&file, "htp = \"x\"\n").unwrap();
        let e = expand(os(&["kestrel", "serve", "--config", f]), known).unwrap_err().to_string();
        assert!(e.contains("unknown key 'htp'") && e.contains("http, snapshot-every"), "{e}");
        assert_eq!(expand(os(&["kestrel", "eval"]), known).unwrap(), os(&["kestrel", "eval"]));
    }
}
