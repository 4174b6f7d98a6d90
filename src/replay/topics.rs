//! Which topics a replay plays: patterns to include and exclude (globs, or
//! regular expressions after `re:`), and ground truth (`/truth/...`),
//! withheld unless asked for, since the pipeline under test must not see
//! the answer.

use crate::error::{Error, Result};

/// Topics under this prefix are ground truth.
pub const TRUTH_PREFIX: &str = "/truth/";

/// Whether a topic is ground truth.
pub fn is_truth(topic: &str) -> bool {
    topic.starts_with(TRUTH_PREFIX) || topic == "/truth"
}

/// A topic pattern: a glob (`/rig/*`, where `*` stays within one level and
/// `**` crosses levels) or, after `re:`, a regular expression searched in
/// the topic (anchor it with `^...$`). It keeps the name its caller gave
/// the setting it came from, for the errors that quote it.
#[derive(Debug, Clone)]
pub struct Pattern {
    name: String,
    text: String,
    matcher: Matcher,
}

#[derive(Debug, Clone)]
enum Matcher {
    Glob(globset::GlobMatcher),
    Regex(regex::Regex),
}

impl Pattern {
    /// Parses `text`; `name` is the caller's name for the setting (a flag,
    /// a key), used in errors ([`Error::Syntax`]).
    pub fn parse(name: &str, text: &str) -> Result<Pattern> {
        let bad = |kind: &str, e: String| Error::Syntax {
            input: format!("{name} = {text:?}"),
            message: format!("not a valid {kind}: {e}"),
        };
        let matcher = match text.strip_prefix("re:") {
            Some(re) => Matcher::Regex(
                regex::Regex::new(re).map_err(|e| bad("regular expression", e.to_string()))?,
            ),
            None => Matcher::Glob(
                globset::GlobBuilder::new(text)
                    .literal_separator(true)
                    .build()
                    .map_err(|e| bad("glob", e.kind().to_string()))?
                    .compile_matcher(),
            ),
        };
        Ok(Pattern {
            name: name.to_string(),
            text: text.to_string(),
            matcher,
        })
    }

    /// `name = "text"`, as errors quote the pattern.
    pub fn quoted(&self) -> String {
        format!("{} = {:?}", self.name, self.text)
    }

    fn matches(&self, topic: &str) -> bool {
        match &self.matcher {
            Matcher::Glob(g) => g.is_match(topic),
            Matcher::Regex(r) => r.is_match(topic),
        }
    }
}

/// Why a topic is or is not played.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Selection {
    Played,
    /// No include pattern matches it.
    NotListed,
    /// An exclude pattern matches it.
    Excluded,
    /// Ground truth, not asked for.
    Withheld,
}

/// The include and exclude patterns and whether truth is played, together.
#[derive(Debug, Clone, Default)]
pub struct TopicFilter {
    /// Topics to play; empty: all.
    pub include: Vec<Pattern>,
    /// Topics not to play.
    pub exclude: Vec<Pattern>,
    /// Also play `/truth/...`.
    pub include_truth: bool,
}

impl TopicFilter {
    pub fn select(&self, topic: &str) -> Selection {
        if !self.include.is_empty() && !self.include.iter().any(|p| p.matches(topic)) {
            Selection::NotListed
        } else if self.exclude.iter().any(|p| p.matches(topic)) {
            Selection::Excluded
        } else if is_truth(topic) && !self.include_truth {
            Selection::Withheld
        } else {
            Selection::Played
        }
    }

    /// The first include pattern that matches none of `topics`.
    pub fn unmatched_include<'a>(&'a self, topics: &[&str]) -> Option<&'a Pattern> {
        self.include
            .iter()
            .find(|p| !topics.iter().any(|t| p.matches(t)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filter(include: &[&str], exclude: &[&str], include_truth: bool) -> Result<TopicFilter> {
        let parse = |name: &str, list: &[&str]| -> Result<Vec<Pattern>> {
            list.iter().map(|p| Pattern::parse(name, p)).collect()
        };
        Ok(TopicFilter {
            include: parse("topics", include)?,
            exclude: parse("exclude_topics", exclude)?,
            include_truth,
        })
    }

    #[test]
    fn topic_patterns_globs_regexes_and_truth() {
        let f = filter(&["/rig/*"], &[], false).unwrap();
        assert_eq!(f.select("/rig/probes"), Selection::Played);
        assert_eq!(
            f.select("/rig/a/b"),
            Selection::NotListed,
            "* stays in one level"
        );
        assert_eq!(f.select("/truth/state"), Selection::NotListed);
        let f = filter(&[], &["re:^/rig/(key|rev)"], false).unwrap();
        assert_eq!(f.select("/rig/probes"), Selection::Played);
        assert_eq!(f.select("/rig/keyphasor"), Selection::Excluded);
        assert_eq!(f.select("/truth/crack"), Selection::Withheld);
        let f = filter(&["/**"], &[], true).unwrap();
        assert_eq!(f.select("/truth/crack"), Selection::Played);
        assert_eq!(f.select("/a/b/c"), Selection::Played);
        let e = filter(&["/rig/["], &[], false).unwrap_err();
        assert!(matches!(e, Error::Syntax { .. }), "{e:?}");
        let e = e.to_string();
        assert!(
            e.starts_with("topics = \"/rig/[\": not a valid glob"),
            "{e}"
        );
        let e = filter(&[], &["re:("], false).unwrap_err().to_string();
        assert!(
            e.starts_with("exclude_topics = \"re:(\": not a valid regular expression"),
            "{e}"
        );
    }
}
