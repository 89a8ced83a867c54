//! The written form of a planner run: `name` or `name:key=value,key=value`.
//!
//! This module only parses the syntax; which names and parameters exist is decided by
//! the planner registry in the worker crate.

use std::fmt;

/// A parsed planner spec: base name plus parameters in the order written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlannerSpec {
    pub name: String,
    pub params: Vec<(String, String)>,
}

impl PlannerSpec {
    /// Parses `name[:key=value,...]`. Names use `[a-z0-9_-]` (`dstar-lite`), keys and
    /// values `[a-z0-9_]`.
    pub fn parse(text: &str) -> Result<Self, PlannerSpecError> {
        let error = |reason: &str| PlannerSpecError {
            spec: text.to_string(),
            reason: reason.to_string(),
        };
        let (name, rest) = match text.split_once(':') {
            Some((name, rest)) => (name, Some(rest)),
            None => (text, None),
        };
        if !is_word(&name.replace('-', "_")) || name.starts_with('-') {
            return Err(error(
                "the planner name must be a non-empty word of [a-z0-9_-]",
            ));
        }
        let mut params: Vec<(String, String)> = Vec::new();
        for pair in rest.into_iter().flat_map(|r| r.split(',')) {
            let Some((key, value)) = pair.split_once('=') else {
                return Err(error(&format!("parameter `{pair}` is not key=value")));
            };
            if !is_word(key) || !is_word(value) {
                return Err(error(&format!(
                    "parameter `{pair}`: key and value must be words of [a-z0-9_]"
                )));
            }
            if params.iter().any(|(k, _)| k == key) {
                return Err(error(&format!("parameter `{key}` is given twice")));
            }
            params.push((key.to_string(), value.to_string()));
        }
        Ok(PlannerSpec {
            name: name.to_string(),
            params,
        })
    }

    /// The value of a parameter, if given.
    pub fn param(&self, key: &str) -> Option<&str> {
        self.params
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

impl fmt::Display for PlannerSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name)?;
        for (i, (key, value)) in self.params.iter().enumerate() {
            f.write_str(if i == 0 { ":" } else { "," })?;
            write!(f, "{key}={value}")?;
        }
        Ok(())
    }
}

fn is_word(text: &str) -> bool {
    !text.is_empty()
        && text
            .bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_')
}

/// A planner spec that does not parse, or names something that does not exist.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("planner `{spec}`: {reason}")]
pub struct PlannerSpecError {
    pub spec: String,
    pub reason: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_name_and_parameters_in_order() {
        let spec = PlannerSpec::parse("makepath:backtrack=tree,choice=random").unwrap();
        assert_eq!(spec.name, "makepath");
        assert_eq!(spec.param("choice"), Some("random"));
        assert_eq!(spec.to_string(), "makepath:backtrack=tree,choice=random");
    }

    #[test]
    fn rejects_malformed_specs() {
        for bad in ["", ":a=b", "x:", "x:a", "x:a=", "x:a=b,a=c", "X", "x:a=B"] {
            assert!(PlannerSpec::parse(bad).is_err(), "{bad:?} should not parse");
        }
    }
}
