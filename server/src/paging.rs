//! Keyset paging for every list, REST and gRPC alike: newest first, a page of at most `limit`
//! rows, and a cursor (the key of the page's last row) that starts the next page after it, so
//! rows created meanwhile neither repeat nor shift a page.

use crate::error::ApiError;

/// Rows a page holds when the request does not say.
pub(crate) const DEFAULT_LIMIT: i64 = 100;
/// Most rows a page may hold.
pub(crate) const MAX_LIMIT: i64 = 1000;

/// Which page a request asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Page {
    /// Only rows with a key below this (the previous page's cursor); `None` from the newest.
    pub(crate) before: Option<i64>,
    /// At most this many rows.
    pub(crate) limit: i64,
}

impl Page {
    /// From REST's `cursor` and `limit` query parameters.
    pub(crate) fn from_query(cursor: Option<i64>, limit: Option<i64>) -> Result<Page, ApiError> {
        let limit = limit.unwrap_or(DEFAULT_LIMIT);
        if !(1..=MAX_LIMIT).contains(&limit) {
            return Err(ApiError::invalid("limit", format!("must be in 1..={MAX_LIMIT}, got {limit}")));
        }
        if let Some(c) = cursor.filter(|c| *c < 1) {
            return Err(ApiError::invalid("cursor", format!("must be at least 1 (a next_cursor), got {c}")));
        }
        Ok(Page { before: cursor, limit })
    }

    /// From gRPC's `page_size` (0: the default) and `page_token` (empty: the first page).
    pub(crate) fn from_request(page_size: i32, page_token: &str) -> Result<Page, ApiError> {
        let limit = if page_size == 0 { None } else { Some(i64::from(page_size)) };
        let cursor = match page_token {
            "" => None,
            t => Some(t.parse::<i64>().map_err(|_| ApiError::invalid("page_token", "not a next_page_token"))?),
        };
        Page::from_query(cursor, limit).map_err(|e| match e.field.as_deref() {
            Some("limit") => ApiError::invalid("page_size", e.message),
            Some("cursor") => ApiError::invalid("page_token", e.message),
            _ => e,
        })
    }

    /// Rows to fetch: one more than the page, to learn whether another page follows.
    pub(crate) fn fetch(&self) -> i64 {
        self.limit + 1
    }

    /// Cuts `rows` (fetched with [`Page::fetch`], each with its key) to the page; returns the
    /// page and the cursor of the next one, if any.
    pub(crate) fn cut<T>(&self, mut rows: Vec<(i64, T)>) -> (Vec<T>, Option<i64>) {
        let more = rows.len() as i64 > self.limit;
        rows.truncate(self.limit as usize);
        let next = if more { rows.last().map(|(key, _)| *key) } else { None };
        (rows.into_iter().map(|(_, row)| row).collect(), next)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_page_is_cut_to_its_limit_and_says_where_the_next_starts() {
        let page = Page::from_query(None, Some(2)).unwrap();
        assert_eq!(page.fetch(), 3);
        assert_eq!(page.cut(vec![(9, 'a'), (7, 'b'), (4, 'c')]), (vec!['a', 'b'], Some(7)));
        assert_eq!(page.cut(vec![(9, 'a'), (7, 'b')]), (vec!['a', 'b'], None), "no page after the last");
    }

    #[test]
    fn bad_sizes_and_tokens_name_their_field() {
        assert_eq!(Page::from_query(None, Some(0)).unwrap_err().field.as_deref(), Some("limit"));
        assert_eq!(Page::from_query(Some(0), None).unwrap_err().field.as_deref(), Some("cursor"));
        assert_eq!(Page::from_request(5000, "").unwrap_err().field.as_deref(), Some("page_size"));
        assert_eq!(Page::from_request(0, "x").unwrap_err().field.as_deref(), Some("page_token"));
        assert_eq!(Page::from_request(0, "12").unwrap(), Page { before: Some(12), limit: DEFAULT_LIMIT });
    }
}
