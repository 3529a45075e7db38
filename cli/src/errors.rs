//! How a failed command is told to its user: one line, then each cause on its own line, and a
//! hint where the fix is known. Never a backtrace, whatever `RUST_BACKTRACE` says: `-v` adds the
//! full report (with a backtrace when one was captured) for those who want it.

use std::fmt::Write as _;

/// The text `kestrel` prints on standard error when a command fails.
pub fn render(e: &anyhow::Error, verbose: bool) -> String {
    let mut text = format!("error: {e}\n");
    let mut last = e.to_string();
    for cause in e.chain().skip(1) {
        // Some errors repeat their source in their own message: say each thing once.
        let said = cause.to_string();
        if !last.contains(&said) {
            let _ = writeln!(text, "  caused by: {said}");
        }
        last = said;
    }
    if let Some(hint) = hint(e) {
        let _ = writeln!(text, "hint: {hint}");
    }
    if verbose {
        let _ = writeln!(text, "\n{e:?}");
    }
    text
}

/// Prints [`render`] on standard error.
pub fn report(e: &anyhow::Error, verbose: bool) {
    eprint!("{}", render(e, verbose));
}

/// What to do about `e`, when the error says.
fn hint(e: &anyhow::Error) -> Option<&'static str> {
    for cause in e.chain() {
        if let Some(io) = cause.downcast_ref::<std::io::Error>() {
            if io.kind() == std::io::ErrorKind::ConnectionRefused {
                return Some(REFUSED);
            }
        }
        if let Some(status) = cause.downcast_ref::<tonic::Status>() {
            match status.code() {
                tonic::Code::Unauthenticated => return Some(NO_TOKEN),
                tonic::Code::Unavailable => return Some(REFUSED),
                _ => {}
            }
        }
        let text = cause.to_string();
        if text.contains("Connection refused") || text.contains("tcp connect error") {
            return Some(REFUSED);
        }
        if text.contains("(401)") || text.contains("unauthenticated") {
            return Some(NO_TOKEN);
        }
    }
    None
}

/// Nothing listens where the command looked for U0.
const REFUSED: &str = "is U0 running there? Start it with `kestrel serve`, or point --http / --grpc at it";
/// U0 wants a token.
const NO_TOKEN: &str =
    "pass a token with --token or KESTREL_TOKEN (mint one with `kestrel token create --role operator --name me`)";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_error_is_one_line_then_its_causes_and_a_hint_without_a_backtrace() {
        let refused = std::io::Error::from(std::io::ErrorKind::ConnectionRefused);
        let e = anyhow::Error::new(refused).context("cannot reach U0 at http://127.0.0.1:1");
        let text = render(&e, false);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "error: cannot reach U0 at http://127.0.0.1:1");
        assert!(lines[1].starts_with("  caused by: "), "{text}");
        assert_eq!(lines[2], format!("hint: {REFUSED}"));
        assert_eq!(lines.len(), 3, "{text}");
        assert!(!text.contains("backtrace"), "{text}");
    }
}
