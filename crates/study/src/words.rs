//! Words for messages: the name nearest to a misspelling ("did you mean"), and text cut
//! to a length a message can hold. Every message of the study crate takes them from here.

/// The candidate nearest to `name`, if any is reasonably near.
pub(crate) fn nearest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    candidates
        .into_iter()
        .map(|c| (strsim::levenshtein(name, c), c))
        .min_by_key(|&(d, _)| d)
        .filter(|&(d, c)| d <= (c.len().max(name.len()) / 2).max(2))
        .map(|(_, c)| c)
}

/// `text` cut to `most` characters, with how much was left out.
pub(crate) fn cut(text: &str, most: usize) -> String {
    let n = text.chars().count();
    if n <= most {
        return text.to_string();
    }
    let kept: String = text.chars().take(most).collect();
    format!("{kept}... ({} characters more)", n - most)
}
