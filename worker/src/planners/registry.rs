//! The one place that maps planner spec strings to planners.

use super::bfs::Bfs;
use super::bug1::Bug1;
use super::bug2::Bug2;
use super::dfs::Dfs;
use super::dstar_lite::DStarLite;
use super::makepath::Makepath;
use super::Planner;
use tactbench_schemas::{PlannerSpec, PlannerSpecError};

/// A planner's entry in the catalogue: name, what it is, its parameters.
pub struct Entry {
    pub name: &'static str,
    pub summary: &'static str,
    /// `(key, allowed values with the default first)`.
    pub params: &'static [(&'static str, &'static [&'static str])],
    build: fn(&PlannerSpec) -> Box<dyn Planner>,
}

/// Every planner tactbench knows.
pub const CATALOGUE: &[Entry] = &[
    Entry {
        name: "bfs",
        summary: "breadth-first search with full knowledge of the scene (the baseline)",
        params: &[],
        build: |_| Box::new(Bfs),
    },
    Entry {
        name: "makepath",
        summary: "Hicks & Pettey 1998: line walking plus online DFS over boundary cubes",
        params: &[
            ("backtrack", &["nearest", "tree"]),
            ("choice", &["gradient", "ordered", "random"]),
            ("candidates", &["known", "maybe"]),
        ],
        build: |spec| Box::new(Makepath::from_spec(spec)),
    },
    Entry {
        name: "bug2",
        summary: "Lumelsky & Stepanov 1986: line walking plus wall following (2-D only)",
        params: &[("hand", &["left", "right"])],
        build: |spec| Box::new(Bug2::from_spec(spec)),
    },
    Entry {
        name: "bug1",
        summary: "Lumelsky & Stepanov 1986: circle the whole obstacle, return to its point closest to the goal, leave (2-D only)",
        params: &[],
        build: |_| Box::new(Bug1),
    },
    Entry {
        name: "dfs",
        summary: "online depth-first search over all free cubes, gradient-ordered (the baseline makepath improves on)",
        params: &[],
        build: |_| Box::new(Dfs),
    },
    Entry {
        name: "dstar-lite",
        summary: "Koenig & Likhachev 2002: D* Lite with the freespace assumption, replanning as it senses blocked cubes",
        params: &[],
        build: |_| Box::new(DStarLite),
    },
];

/// Parses and checks a spec such as `makepath:backtrack=tree`; unknown names, keys or
/// values are rejected with the alternatives in the message.
pub fn planner_from_spec(text: &str) -> Result<Box<dyn Planner>, PlannerSpecError> {
    let spec = PlannerSpec::parse(text)?;
    let error = |reason: String| PlannerSpecError {
        spec: text.to_string(),
        reason,
    };
    let Some(entry) = CATALOGUE.iter().find(|e| e.name == spec.name) else {
        let names: Vec<&str> = CATALOGUE.iter().map(|e| e.name).collect();
        return Err(error(format!(
            "unknown planner `{}` (known: {})",
            spec.name,
            names.join(", ")
        )));
    };
    for (key, value) in &spec.params {
        let Some((_, allowed)) = entry.params.iter().find(|(k, _)| k == key) else {
            let keys: Vec<&str> = entry.params.iter().map(|(k, _)| *k).collect();
            let known = if keys.is_empty() {
                "none".to_string()
            } else {
                keys.join(", ")
            };
            return Err(error(format!(
                "unknown parameter `{key}` for {} (parameters: {known})",
                entry.name
            )));
        };
        if !allowed.contains(&value.as_str()) {
            return Err(error(format!(
                "parameter `{key}` = `{value}` (allowed: {})",
                allowed.join(", ")
            )));
        }
    }
    Ok((entry.build)(&spec))
}

/// The value of a parameter, or its default (the first allowed value).
pub(crate) fn param_or_default<'a>(spec: &'a PlannerSpec, planner: &str, key: &str) -> &'a str {
    let entry = CATALOGUE
        .iter()
        .find(|e| e.name == planner)
        .expect("registered planner");
    let default = entry
        .params
        .iter()
        .find(|(k, _)| *k == key)
        .map(|(_, allowed)| allowed[0])
        .expect("registered parameter");
    spec.param(key).unwrap_or(default)
}

/// The canonical spec: name plus the parameters that differ from their defaults, in
/// catalogue order.
pub(crate) fn canonical(planner: &str, values: &[(&str, &str)]) -> String {
    let entry = CATALOGUE
        .iter()
        .find(|e| e.name == planner)
        .expect("registered planner");
    let parts: Vec<String> = entry
        .params
        .iter()
        .filter_map(|(key, allowed)| {
            let value = values.iter().find(|(k, _)| k == key).map(|(_, v)| *v)?;
            (value != allowed[0]).then(|| format!("{key}={value}"))
        })
        .collect();
    if parts.is_empty() {
        planner.to_string()
    } else {
        format!("{planner}:{}", parts.join(","))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builds_known_planners_with_canonical_specs() {
        assert_eq!(planner_from_spec("bfs").unwrap().spec(), "bfs");
        assert_eq!(
            planner_from_spec("makepath:choice=random,backtrack=tree")
                .unwrap()
                .spec(),
            "makepath:backtrack=tree,choice=random"
        );
        assert_eq!(
            planner_from_spec("makepath:choice=gradient")
                .unwrap()
                .spec(),
            "makepath"
        );
        assert_eq!(
            planner_from_spec("bug2:hand=right").unwrap().spec(),
            "bug2:hand=right"
        );
    }

    #[test]
    fn rejects_unknown_names_keys_and_values() {
        let err = planner_from_spec("astar").err().unwrap();
        assert!(err.to_string().contains("unknown planner `astar`"), "{err}");
        let err = planner_from_spec("makepath:speed=fast").err().unwrap();
        assert!(
            err.to_string().contains("unknown parameter `speed`"),
            "{err}"
        );
        let err = planner_from_spec("bug2:hand=middle").err().unwrap();
        assert!(err.to_string().contains("allowed: left, right"), "{err}");
        assert!(planner_from_spec("bfs:x=y").is_err());
    }
}
