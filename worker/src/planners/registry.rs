//! The one place that maps planner spec strings to planners.

use super::alg1;
use super::alg2;
use super::bfs::{self, Bfs};
use super::bug1::{self, Bug1};
use super::bug2::{self, Bug2};
use super::com::{self, Com};
use super::dfs::{self, Dfs};
use super::distbug;
use super::dstar_lite::{self, DStarLite};
use super::external::{self, External};
use super::makepath::{self, Makepath};
use super::pledge::{self, Pledge};
use super::random_walk::{self, RandomWalk};
use super::rev1;
use super::rev2;
use super::wall_follower::{self, WallFollower};
use super::{Bound, Description, Planner};
use tactbench_schemas::{PlannerSpec, PlannerSpecError};

/// A planner's entry in the catalogue: its description and how to build it.
pub struct Entry {
    pub description: &'static Description,
    build: fn(&PlannerSpec) -> Box<dyn Planner>,
}

/// Every planner tactbench knows: one line per planner file.
pub const CATALOGUE: &[Entry] = &[
    Entry {
        description: &bfs::DESCRIPTION,
        build: |_| Box::new(Bfs),
    },
    Entry {
        description: &makepath::DESCRIPTION,
        build: |spec| Box::new(Makepath::from_spec(spec)),
    },
    Entry {
        description: &bug2::DESCRIPTION,
        build: |spec| Box::new(Bug2::from_spec(spec)),
    },
    Entry {
        description: &bug1::DESCRIPTION,
        build: |spec| Box::new(Bug1::from_spec(spec)),
    },
    Entry {
        description: &dfs::DESCRIPTION,
        build: |spec| Box::new(Dfs::from_spec(spec)),
    },
    Entry {
        description: &dstar_lite::DESCRIPTION,
        build: |_| Box::new(DStarLite),
    },
    Entry {
        description: &wall_follower::DESCRIPTION,
        build: |spec| Box::new(WallFollower::from_spec(spec)),
    },
    Entry {
        description: &com::DESCRIPTION,
        build: |spec| Box::new(Com::from_spec(spec)),
    },
    Entry {
        description: &pledge::DESCRIPTION,
        build: |spec| Box::new(Pledge::from_spec(spec)),
    },
    Entry {
        description: &random_walk::DESCRIPTION,
        build: |_| Box::new(RandomWalk),
    },
    Entry {
        description: &alg1::DESCRIPTION,
        build: |spec| Box::new(alg1::planner(spec)),
    },
    Entry {
        description: &alg2::DESCRIPTION,
        build: |spec| Box::new(alg2::planner(spec)),
    },
    Entry {
        description: &distbug::DESCRIPTION,
        build: |spec| Box::new(distbug::planner(spec)),
    },
    Entry {
        description: &rev1::DESCRIPTION,
        build: |spec| Box::new(rev1::planner(spec)),
    },
    Entry {
        description: &rev2::DESCRIPTION,
        build: |spec| Box::new(rev2::planner(spec)),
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
    let entry = CATALOGUE.iter().find(|e| e.description.name == spec.name);
    let external = entry
        .is_none()
        .then(|| external::registered(&spec.name))
        .flatten();
    let Some(description) = entry
        .map(|e| e.description)
        .or(external.as_ref().map(|x| x.description))
    else {
        let mut names: Vec<String> = CATALOGUE
            .iter()
            .map(|e| e.description.name.to_string())
            .collect();
        names.extend(external::names());
        return Err(error(format!(
            "unknown planner `{}` (known: {}; another program is registered with \
             --planner-cmd NAME=COMMAND)",
            spec.name,
            names.join(", ")
        )));
    };
    for (key, value) in &spec.params {
        let Some(param) = description.params.iter().find(|p| p.key == key) else {
            let keys: Vec<&str> = description.params.iter().map(|p| p.key).collect();
            let known = if keys.is_empty() {
                "none".to_string()
            } else {
                keys.join(", ")
            };
            return Err(error(format!(
                "unknown parameter `{key}` for {} (parameters: {known})",
                description.name
            )));
        };
        if !param.values.contains(&value.as_str()) {
            return Err(error(format!(
                "parameter `{key}` = `{value}` (allowed: {})",
                param.values.join(", ")
            )));
        }
    }
    Ok(match (entry, external) {
        (Some(entry), _) => (entry.build)(&spec),
        (None, Some(external)) => Box::new(External::new(external, &spec)),
        (None, None) => unreachable!("a description was found"),
    })
}

/// The worst case the source of the built-in planner `name` publishes (`None` for
/// external programs and for planners whose source states none).
pub fn published_bound(name: &str) -> Option<Bound> {
    (CATALOGUE.iter().find(|e| e.description.name == name)).and_then(|e| e.description.bound)
}

/// Whether `name` is a planner built into tactbench (not an external program).
pub fn is_built_in(name: &str) -> bool {
    CATALOGUE.iter().any(|e| e.description.name == name)
}

/// [`planner_from_spec`] for built-in planners only: what the `climb` generator runs
/// while a scene is built, where no external program may take part.
pub fn built_in_from_spec(text: &str) -> Result<Box<dyn Planner>, PlannerSpecError> {
    let name = PlannerSpec::parse(text)?.name;
    if !is_built_in(&name) {
        let known: Vec<&str> = CATALOGUE.iter().map(|e| e.description.name).collect();
        return Err(PlannerSpecError {
            spec: text.to_string(),
            reason: format!(
                "`{name}` is not a built-in planner (known: {}); a climb runs its planner \
                 while the scene is built, which only built-in planners can do",
                known.join(", ")
            ),
        });
    }
    planner_from_spec(text)
}

/// Whether a spec names a built-in planner with known parameters (a `climb_planner`).
pub fn check_built_in_spec(text: &str) -> Result<(), PlannerSpecError> {
    built_in_from_spec(text).map(|_| ())
}

/// Whether a spec names a known planner with known parameters: the check
/// [`tactbench_schemas::sweep::Sweep::parse`] takes.
pub fn check_spec(text: &str) -> Result<(), PlannerSpecError> {
    planner_from_spec(text).map(|_| ())
}

/// The canonical spec: name plus the parameters that differ from their defaults, in
/// the description's order.
pub(crate) fn canonical(description: &Description, values: &[(&str, &str)]) -> String {
    let parts: Vec<String> = description
        .params
        .iter()
        .filter_map(|param| {
            let value = values
                .iter()
                .find(|(k, _)| *k == param.key)
                .map(|(_, v)| *v)?;
            (value != param.values[0]).then(|| format!("{}={value}", param.key))
        })
        .collect();
    if parts.is_empty() {
        description.name.to_string()
    } else {
        format!("{}:{}", description.name, parts.join(","))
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
