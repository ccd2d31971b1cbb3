//! "Did you mean ...?": the nearest known name to a misspelt one, for every layer that
//! checks a name (the model file, the checks, a run's overrides).

/// The known name nearest to `word` when it is near enough to be the one meant.
pub fn closest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    candidates
        .into_iter()
        .map(|c| (edit_distance(word, c), c))
        // A short name is one letter away from most others: suggest only for longer ones.
        .filter(|(d, c)| *d > 0 && word.len() > 2 && *d <= (c.len().max(word.len()) / 3).max(1))
        .min_by_key(|&(d, c)| (d, c))
        .map(|(_, c)| c)
}

pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

pub fn did_you_mean(suggestion: Option<&str>) -> String {
    suggestion
        .map(|s| format!("; did you mean `{s}`?"))
        .unwrap_or_default()
}

/// "; did you mean `x`?" for the name of `known` nearest `name`, where one is near.
pub fn nearest_hint(name: &str, known: &[String]) -> String {
    did_you_mean(closest(name, known.iter().map(String::as_str)))
}
