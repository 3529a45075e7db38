//! CSV text, the one writer every table of the report uses.

/// CSV text of `header` and `rows`, quoted where a field needs it (RFC 4180, the `csv` crate).
pub fn csv<S: AsRef<str>>(header: &[S], rows: impl IntoIterator<Item = Vec<String>>) -> String {
    let mut w = ::csv::Writer::from_writer(Vec::new());
    // Writing to memory fails only on rows of unequal length, which these builders never make.
    let _ = w.write_record(header.iter().map(AsRef::as_ref));
    for row in rows {
        let _ = w.write_record(&row);
    }
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}
