//! An error with its causes as one line, the way both front ends print it.

/// `e`'s message, then each cause's that it does not already contain, joined by `": "`.
///
/// Library errors name their cause in their own message (`calibrating the alarm thresholds:
/// ...`) and also return it from `source()`, so a plain walk of the chain says the cause
/// twice or more; this says it once.
pub fn report(e: &(dyn std::error::Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(cause) = source {
        let more = cause.to_string();
        if !text.contains(&more) {
            text.push_str(": ");
            text.push_str(&more);
        }
        source = cause.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use super::report;

    #[derive(Debug, thiserror::Error)]
    #[error("leaf")]
    struct Leaf;

    #[derive(Debug, thiserror::Error)]
    #[error("middle: {0}")]
    struct Middle(#[source] Leaf);

    #[derive(Debug, thiserror::Error)]
    #[error("top")]
    struct Top(#[source] Middle);

    #[test]
    fn each_cause_is_said_once() {
        assert_eq!(report(&Middle(Leaf)), "middle: leaf");
        assert_eq!(report(&Top(Middle(Leaf))), "top: middle: leaf");
    }
}
