//! The two SQL dialects the store speaks. Every statement is written once, in SQLite's text with
//! `?` or `?N` placeholders; for PostgreSQL the placeholders become `$N`. The few things the two
//! engines spell differently are written as a template in braces, filled per dialect:
//!
//! - `{now_ms}`: the database's clock in ms since the Unix epoch (leases use the database's clock,
//!   so replicas on hosts whose clocks disagree still agree on who holds what);
//! - `{now_text}`: the database's clock as `YYYY-MM-DDTHH:MM:SS.mmmZ`, the text of `created_at`;
//! - `{skip_locked}`: `FOR UPDATE SKIP LOCKED` on PostgreSQL, nothing on SQLite, where
//!   `BEGIN IMMEDIATE` already makes each claiming transaction the only writer;
//! - `{job_seq}`: the jobs' insertion order (SQLite's rowid, PostgreSQL's identity column).

use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

/// Which engine a statement is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Dialect {
    /// SQLite, the embedded default.
    Sqlite,
    /// PostgreSQL, for several U0 replicas.
    Postgres,
}

impl Dialect {
    /// `sql` in this dialect. Each distinct statement is translated once and kept for the
    /// process's life (the set is the store's fixed statements).
    pub(crate) fn sql(self, sql: &'static str) -> &'static str {
        static CACHE: OnceLock<Mutex<HashMap<(Dialect, &'static str), &'static str>>> = OnceLock::new();
        let cache = CACHE.get_or_init(Default::default);
        let mut cache = cache.lock().unwrap_or_else(|p| p.into_inner());
        cache.entry((self, sql)).or_insert_with(|| Box::leak(self.translate(sql).into_boxed_str()))
    }

    /// The translation itself: templates filled, and for PostgreSQL `?` becomes `$k` (k counting
    /// from 1) and `?N` becomes `$N`. No statement of the store has a `?` or `{` inside a string
    /// literal, which this does not look into.
    fn translate(self, sql: &str) -> String {
        let filled = FRAGMENTS.iter().fold(sql.to_string(), |text, (template, sqlite, postgres)| {
            text.replace(template, if self == Dialect::Sqlite { sqlite } else { postgres })
        });
        if self == Dialect::Sqlite {
            return filled;
        }
        // SQLite numbers a bare `?` after `?N` as N+1; this counts bare ones from 1. No statement
        // mixes the two.
        let bytes = filled.as_bytes();
        let numbered_at = |i: usize| bytes.get(i + 1).is_some_and(u8::is_ascii_digit);
        let marks: Vec<usize> = (0..bytes.len()).filter(|&i| bytes[i] == b'?').collect();
        debug_assert!(
            marks.iter().all(|&i| numbered_at(i)) || marks.iter().all(|&i| !numbered_at(i)),
            "a statement mixes ? and ?N: {sql}"
        );
        let mut out = String::with_capacity(filled.len() + 16);
        let mut next = 1;
        let mut chars = filled.chars().peekable();
        while let Some(c) = chars.next() {
            if c != '?' {
                out.push(c);
                continue;
            }
            out.push('$');
            if chars.peek().is_some_and(char::is_ascii_digit) {
                while let Some(d) = chars.next_if(char::is_ascii_digit) {
                    out.push(d);
                }
            } else {
                out.push_str(&next.to_string());
                next += 1;
            }
        }
        out
    }
}

/// Each template and what it becomes on SQLite and on PostgreSQL.
const FRAGMENTS: [(&str, &str, &str); 4] = [
    (
        "{now_ms}",
        "CAST((julianday('now') - 2440587.5) * 86400000.0 AS INTEGER)",
        "CAST(EXTRACT(EPOCH FROM clock_timestamp()) * 1000 AS BIGINT)",
    ),
    (
        "{now_text}",
        "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')",
        "to_char(clock_timestamp() AT TIME ZONE 'UTC', 'YYYY-MM-DD\"T\"HH24:MI:SS.MS\"Z\"')",
    ),
    ("{skip_locked}", "", "FOR UPDATE SKIP LOCKED"),
    ("{job_seq}", "rowid", "seq"),
];

#[cfg(test)]
mod tests {
    use super::Dialect;

    #[test]
    fn placeholders_and_templates_are_translated_per_dialect() {
        let sql = "SELECT a FROM t WHERE ?1 IS NULL OR b < ?1 LIMIT ?2";
        assert_eq!(Dialect::Sqlite.sql(sql), sql);
        assert_eq!(Dialect::Postgres.sql(sql), "SELECT a FROM t WHERE $1 IS NULL OR b < $1 LIMIT $2");
        assert_eq!(
            Dialect::Postgres.sql("UPDATE t SET a = ?, b = ? WHERE c = ?"),
            "UPDATE t SET a = $1, b = $2 WHERE c = $3"
        );
        let claim = "SELECT id FROM jobs WHERE e < {now_ms} ORDER BY {job_seq} LIMIT 1 {skip_locked}";
        assert!(Dialect::Postgres.sql(claim).ends_with("ORDER BY seq LIMIT 1 FOR UPDATE SKIP LOCKED"));
        assert!(Dialect::Sqlite.sql(claim).ends_with("ORDER BY rowid LIMIT 1 "));
        assert!(!Dialect::Sqlite.sql(claim).contains('{'));
    }
}
