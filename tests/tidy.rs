//! Tidy: the rules of `ARCHITECTURE.md` that a program can check, checked on the source
//! tree (rust-analyzer style). Which crate may name which heavy dependency is read from
//! the `May name:` line under each crate's heading in the codemap, so the codemap and the
//! check cannot drift apart. A rule broken names the file and the rule.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Every file below `folder` whose name ends with one of `endings`, as paths relative to
/// the workspace root.
fn files(folder: &str, endings: &[&str]) -> Vec<String> {
    let root = root();
    let mut out = Vec::new();
    let mut stack = vec![root.join(folder)];
    while let Some(path) = stack.pop() {
        if path.is_dir() {
            stack.extend(std::fs::read_dir(&path).unwrap().map(|e| e.unwrap().path()));
        } else if endings.iter().any(|e| path.to_string_lossy().ends_with(e)) {
            let relative = path.strip_prefix(&root).unwrap();
            out.push(relative.to_string_lossy().into_owned());
        }
    }
    out.sort();
    out
}

fn read(relative: &str) -> String {
    std::fs::read_to_string(root().join(relative)).unwrap()
}

/// The code of a file (comments after `//` dropped), line by line.
fn code_lines(text: &str) -> Vec<String> {
    text.lines()
        .map(|l| l.split("//").next().unwrap_or("").to_string())
        .collect()
}

/// The line ranges of a file's inline test modules: `#[cfg(test)]` followed by
/// `mod NAME {`, up to the matching brace (counted in `code`, comments stripped).
fn test_module_ranges(code: &[String]) -> Vec<std::ops::Range<usize>> {
    let mut ranges = Vec::new();
    let mut i = 0;
    while i + 1 < code.len() {
        let next = code[i + 1].trim();
        if code[i].trim() != "#[cfg(test)]" || !(next.starts_with("mod ") && next.ends_with('{')) {
            i += 1;
            continue;
        }
        let mut depth = 0i64;
        let mut j = i + 1;
        while j < code.len() {
            depth += code[j].matches('{').count() as i64 - code[j].matches('}').count() as i64;
            j += 1;
            if depth <= 0 {
                break;
            }
        }
        ranges.push(i..j);
        i = j;
    }
    ranges
}

/// The code of a file outside its inline test modules, one entry per line so that line
/// numbers stay true: the lines of a test module are empty. Other `#[cfg(test)]` items
/// (an import, a helper) are code like any other.
fn code_outside_tests(text: &str) -> Vec<String> {
    let mut lines = code_lines(text);
    for range in test_module_ranges(&lines) {
        for line in &mut lines[range] {
            line.clear();
        }
    }
    lines
}

/// The files that are test modules of library code: declared `#[cfg(test)] mod NAME;`
/// in a library file, so `NAME.rs` beside a `mod.rs` or `lib.rs`, else in the folder
/// named after the declaring file.
fn test_module_files(library: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    for relative in library {
        let lines = code_lines(&read(relative));
        for pair in lines.windows(2) {
            let next = pair[1].trim();
            let Some(name) = next.strip_prefix("mod ").and_then(|n| n.strip_suffix(';')) else {
                continue;
            };
            if pair[0].trim() != "#[cfg(test)]" {
                continue;
            }
            let path = std::path::Path::new(relative);
            let file = path.file_name().and_then(|f| f.to_str()).unwrap_or("");
            let folder = match file {
                "mod.rs" | "lib.rs" | "main.rs" => path.parent().map(|p| p.to_path_buf()),
                _ => Some(path.with_extension("")),
            };
            if let Some(folder) = folder {
                for candidate in [format!("{name}.rs"), format!("{name}/mod.rs")] {
                    let module = folder.join(candidate).to_string_lossy().into_owned();
                    if library.contains(&module) {
                        out.push(module);
                    }
                }
            }
        }
    }
    out
}

/// The dependencies whose use is restricted, and how code and manifests spell them.
const RESTRICTED: &[(&str, &[&str], &[&str])] = &[
    // (name in the codemap, spellings in code, dependency keys in a Cargo.toml)
    ("zenoh", &["zenoh::"], &["zenoh"]),
    (
        "arrow",
        &["arrow_"],
        &[
            "arrow-array",
            "arrow-schema",
            "arrow-buffer",
            "arrow-ipc",
            "arrow-select",
        ],
    ),
    ("parquet", &["parquet::"], &["parquet"]),
    ("rayon", &["rayon::"], &["rayon"]),
    ("tokio", &["tokio::", "#[tokio"], &["tokio"]),
    ("anyhow", &["anyhow::", "anyhow!"], &["anyhow"]),
];

/// The folders the codemap gives rules for, and where that folder's code lives.
const FOLDERS: &[&str] = &[
    "schemas", "tables", "bus", "worker", "service", "client", "tests", "sdk/rust",
];

/// `folder → dependency → the sub-paths it may be named in ("" = anywhere)`, from the
/// `May name:` lines of ARCHITECTURE.md.
fn allowances() -> BTreeMap<String, BTreeMap<String, Vec<String>>> {
    let text = read("ARCHITECTURE.md");
    let mut out = BTreeMap::new();
    let mut folder: Option<String> = None;
    for line in text.lines() {
        if let Some(heading) = line.strip_prefix("## ") {
            folder = heading.split_whitespace().next().map(str::to_string);
        }
        let Some(rule) = line.strip_prefix("May name: ") else {
            continue;
        };
        let folder = folder
            .clone()
            .expect("a May name: line under a crate heading");
        let mut allowed: BTreeMap<String, Vec<String>> = BTreeMap::new();
        for item in rule.trim_end_matches('.').split(", ") {
            if item == "none of them" {
                continue;
            }
            let ticked: Vec<&str> = item.split('`').skip(1).step_by(2).collect();
            assert!(
                !ticked.is_empty(),
                "ARCHITECTURE.md: {folder}: cannot read {item:?}"
            );
            let place = ticked.get(1).map_or("", |p| p).to_string();
            allowed
                .entry(ticked[0].to_string())
                .or_default()
                .push(place);
        }
        out.insert(folder, allowed);
    }
    out
}

#[test]
fn the_codemap_gives_every_crate_its_may_name_line() {
    let rules = allowances();
    for folder in FOLDERS {
        assert!(
            rules.contains_key(*folder),
            "ARCHITECTURE.md: no `May name:` line under ## {folder}"
        );
        for dependency in rules[*folder].keys() {
            assert!(
                RESTRICTED.iter().any(|(name, _, _)| name == dependency),
                "ARCHITECTURE.md: {folder} may name {dependency}, which tidy does not know"
            );
        }
    }
}

/// Whether `relative` (a file of `folder`) may name `dependency`. A manifest may name it
/// when any file of the crate may.
fn may_name(
    rules: &BTreeMap<String, Vec<String>>,
    folder: &str,
    relative: &str,
    dep: &str,
) -> bool {
    let Some(places) = rules.get(dep) else {
        return false;
    };
    relative.ends_with("Cargo.toml")
        || places
            .iter()
            .any(|p| p.is_empty() || relative.starts_with(&format!("{folder}/{p}")))
}

fn names_in_manifest(text: &str, keys: &[&str]) -> bool {
    text.lines().any(|line| {
        keys.iter().any(|key| {
            line.strip_prefix(key)
                .is_some_and(|rest| rest.starts_with([' ', '=', '.']))
        })
    })
}

#[test]
fn each_dependency_is_named_only_where_the_codemap_allows() {
    let rules = allowances();
    let mut broken = Vec::new();
    for folder in FOLDERS {
        let allowed = &rules[*folder];
        for relative in files(folder, &[".rs", "Cargo.toml"]) {
            if relative == "tests/tidy.rs" {
                continue;
            }
            let text = read(&relative);
            let code = code_lines(&text);
            for (dependency, spellings, keys) in RESTRICTED {
                let named = if relative.ends_with("Cargo.toml") {
                    names_in_manifest(&text, keys)
                } else {
                    code.iter().any(|l| spellings.iter().any(|s| l.contains(s)))
                };
                if named && !may_name(allowed, folder, &relative, dependency) {
                    broken.push(format!(
                        "{relative} names {dependency}; ARCHITECTURE.md lets {folder} name: {:?}",
                        allowed
                    ));
                }
            }
        }
    }
    assert!(broken.is_empty(), "{}", broken.join("\n"));
}

/// Library code: every crate's `src` except binaries (the client is a binary only) and
/// the files of test modules.
fn library_files() -> Vec<String> {
    let all: Vec<String> = [
        "schemas/src",
        "tables/src",
        "bus/src",
        "worker/src",
        "service/src",
    ]
    .iter()
    .flat_map(|folder| files(folder, &[".rs"]))
    .filter(|f| f != "service/src/main.rs")
    .collect();
    let tests = test_module_files(&all);
    all.into_iter().filter(|f| !tests.contains(f)).collect()
}

/// `file:line: code` of every line of library code (as `lines` of a file's text gives
/// them) that `broken` flags.
fn library_lines_where(lines: fn(&str) -> Vec<String>, broken: fn(&str) -> bool) -> Vec<String> {
    let mut out = Vec::new();
    for relative in library_files() {
        for (i, line) in lines(&read(&relative)).iter().enumerate() {
            if broken(line) {
                out.push(format!("{relative}:{}: {}", i + 1, line.trim()));
            }
        }
    }
    out
}

/// Where a library file's syntax gives an error as text: a `Result` whose error type is
/// `String` or `&str` (written anywhere: a signature, a `let`, a field, an alias), or an
/// error made as text and not converted (`Err(format!(..))`, `Err(x.to_string())`,
/// `.map_err(|e| e.to_string())`), which an inferred `Result<_, String>` would hide.
/// Inline `#[cfg(test)]` modules are not read. Each finding names its function.
#[derive(Default)]
struct TextErrors {
    function: Vec<String>,
    found: Vec<String>,
}

impl TextErrors {
    fn note(&mut self, what: &str) {
        let function = self.function.last().map_or("(top level)", String::as_str);
        self.found.push(format!("{function}: {what}"));
    }
}

fn is_test_only(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| {
        a.path().is_ident("cfg")
            && a.parse_args::<syn::Meta>()
                .is_ok_and(|m| m.path().is_ident("test"))
    })
}

/// Whether a type is `String` or `&str`.
fn is_text_type(ty: &syn::Type) -> bool {
    match ty {
        syn::Type::Path(p) => p.path.is_ident("String"),
        syn::Type::Reference(r) => matches!(&*r.elem, syn::Type::Path(p) if p.path.is_ident("str")),
        _ => false,
    }
}

/// Whether an expression makes a `String` (and leaves it one).
fn makes_text(expr: &syn::Expr) -> bool {
    match expr {
        syn::Expr::Macro(m) => m.mac.path.is_ident("format"),
        syn::Expr::MethodCall(c) => c.method == "to_string" || c.method == "to_owned",
        syn::Expr::Call(c) => {
            matches!(&*c.func, syn::Expr::Path(p) if p.path.segments.len() == 2
                && p.path.segments[0].ident == "String"
                && p.path.segments[1].ident == "from")
        }
        syn::Expr::Paren(p) => makes_text(&p.expr),
        syn::Expr::Block(b) => {
            matches!(b.block.stmts.last(), Some(syn::Stmt::Expr(e, None)) if makes_text(e))
        }
        _ => false,
    }
}

impl<'ast> syn::visit::Visit<'ast> for TextErrors {
    fn visit_item_mod(&mut self, item: &'ast syn::ItemMod) {
        if !is_test_only(&item.attrs) {
            syn::visit::visit_item_mod(self, item);
        }
    }

    fn visit_item_fn(&mut self, item: &'ast syn::ItemFn) {
        if is_test_only(&item.attrs) {
            return;
        }
        self.function.push(item.sig.ident.to_string());
        syn::visit::visit_item_fn(self, item);
        self.function.pop();
    }

    fn visit_impl_item_fn(&mut self, item: &'ast syn::ImplItemFn) {
        if is_test_only(&item.attrs) {
            return;
        }
        self.function.push(item.sig.ident.to_string());
        syn::visit::visit_impl_item_fn(self, item);
        self.function.pop();
    }

    fn visit_type_path(&mut self, ty: &'ast syn::TypePath) {
        if let Some(last) = ty.path.segments.last() {
            if let syn::PathArguments::AngleBracketed(args) = &last.arguments {
                let types: Vec<&syn::Type> = args
                    .args
                    .iter()
                    .filter_map(|a| match a {
                        syn::GenericArgument::Type(t) => Some(t),
                        _ => None,
                    })
                    .collect();
                if last.ident == "Result" && types.len() == 2 && is_text_type(types[1]) {
                    self.note("a Result whose error is text");
                }
            }
        }
        syn::visit::visit_type_path(self, ty);
    }

    fn visit_expr_call(&mut self, call: &'ast syn::ExprCall) {
        let is_err = matches!(&*call.func, syn::Expr::Path(p) if p.path.is_ident("Err"));
        if is_err && call.args.len() == 1 && makes_text(&call.args[0]) {
            self.note("Err(..) of text");
        }
        syn::visit::visit_expr_call(self, call);
    }

    fn visit_expr_method_call(&mut self, call: &'ast syn::ExprMethodCall) {
        if call.method == "map_err" && call.args.len() == 1 {
            if let syn::Expr::Closure(closure) = &call.args[0] {
                if makes_text(&closure.body) {
                    self.note(".map_err(..) to text");
                }
            }
        }
        syn::visit::visit_expr_method_call(self, call);
    }
}

/// [`TextErrors`] of a file's source, or why it does not parse.
fn text_errors(source: &str) -> Result<Vec<String>, syn::Error> {
    let file = syn::parse_file(source)?;
    let mut visitor = TextErrors::default();
    syn::visit::Visit::visit_file(&mut visitor, &file);
    Ok(visitor.found)
}

#[test]
fn library_errors_are_typed_not_strings() {
    let mut broken = Vec::new();
    for relative in library_files() {
        match text_errors(&read(&relative)) {
            Ok(found) => broken.extend(found.into_iter().map(|f| format!("{relative}: {f}"))),
            Err(e) => broken.push(format!("{relative}: does not parse: {e}")),
        }
    }
    assert!(
        broken.is_empty(),
        "errors as text in library code (give the error a type):\n{}",
        broken.join("\n")
    );
}

#[test]
fn the_typed_error_rule_sees_through_inference_and_skips_tests() {
    let inferred = r#"
        fn fetch() -> Option<u8> {
            let got = source().map_err(|e| e.to_string());
            let checked = got.and_then(|v| if v > 3 { Err(format!("{v}")) } else { Ok(v) });
            checked.ok()
        }
        type Answer = std::result::Result<u8, &'static str>;
        #[cfg(test)]
        mod tests {
            fn helper() -> Result<(), String> { Err("x".to_string()) }
        }
    "#;
    let found = text_errors(inferred).unwrap();
    assert_eq!(
        found,
        [
            "fetch: .map_err(..) to text",
            "fetch: Err(..) of text",
            "(top level): a Result whose error is text"
        ]
    );
    let typed = "fn f() -> Result<(), Typed> { Err(format!(\"x\").into()) }";
    assert!(text_errors(typed).unwrap().is_empty());
}

#[test]
fn library_code_does_not_unwrap() {
    // Data from the bus and from files is checked and its errors returned; what cannot
    // fail is an `expect` that says why.
    let broken = library_lines_where(code_outside_tests, |line| line.contains(".unwrap()"));
    assert!(
        broken.is_empty(),
        "unwrap() in library code:\n{}",
        broken.join("\n")
    );
}

#[test]
fn every_module_says_what_it_is_for_in_a_doc_comment() {
    let mut undocumented = Vec::new();
    for folder in FOLDERS {
        for relative in files(folder, &[".rs"]) {
            let text = read(&relative);
            let first = text
                .lines()
                .find(|l| !l.trim().is_empty() && !l.starts_with("#!["))
                .unwrap_or("");
            if !first.starts_with("//!") {
                undocumented.push(relative);
            }
        }
    }
    assert!(
        undocumented.is_empty(),
        "no //! doc at the top of: {undocumented:?}"
    );
}

/// The dependency names of a manifest's `[dependencies]`, `[dev-dependencies]` and
/// `[build-dependencies]` tables.
fn declared_dependencies(manifest: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_dependencies = false;
    for line in manifest.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            in_dependencies = line.ends_with("dependencies]");
        } else if in_dependencies && !line.is_empty() && !line.starts_with('#') {
            let key = line.split(['=', '.', ' ']).next().unwrap_or("");
            out.push(key.to_string());
        }
    }
    out
}

#[test]
fn every_declared_dependency_is_used() {
    // (What `cargo machete` checks, without installing it.) The client's integration
    // tests live in the workspace's tests/ folder.
    let crates: &[(&str, &[&str])] = &[
        ("schemas", &["schemas"]),
        ("tables", &["tables"]),
        ("bus", &["bus"]),
        ("worker", &["worker"]),
        ("service", &["service"]),
        ("client", &["client", "tests"]),
        ("testkit", &["testkit"]),
    ];
    let mut unused = Vec::new();
    for (folder, code_folders) in crates {
        let code: String = code_folders
            .iter()
            .flat_map(|f| files(f, &[".rs"]))
            .map(|f| read(&f))
            .collect();
        for dependency in declared_dependencies(&read(&format!("{folder}/Cargo.toml"))) {
            if *folder == "client" && FEATURE_UNIFIERS.contains(&dependency.as_str()) {
                continue;
            }
            let in_code = dependency.replace('-', "_");
            if !code.contains(&format!("{in_code}::")) && !code.contains(&format!("use {in_code}"))
            {
                unused.push(format!("{folder}/Cargo.toml: {dependency}"));
            }
        }
    }
    assert!(
        unused.is_empty(),
        "declared but never used:\n{}",
        unused.join("\n")
    );
}

/// The Rust SDK is what an entrant links: it must not bring tactbench's own crates (and
/// with them the scene) into a planner's process.
#[test]
fn the_rust_sdk_depends_on_no_tactbench_crate() {
    let manifest = read("sdk/rust/Cargo.toml");
    let dependencies = manifest
        .split("[dependencies]")
        .nth(1)
        .expect("sdk/rust/Cargo.toml has [dependencies]");
    for line in dependencies.lines().take_while(|l| !l.starts_with('[')) {
        assert!(
            !line.trim_start().starts_with("tactbench"),
            "sdk/rust depends on {line:?}"
        );
    }
}

/// Dependencies the client declares only for their features (client/Cargo.toml says why).
const FEATURE_UNIFIERS: &[&str] = &["getrandom", "regex-automata", "regex-syntax"];

/// `cargo tree` lines `name version features` of a build, without the `(*)` marks.
fn resolved_features(args: &[&str]) -> std::collections::BTreeSet<String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let output = std::process::Command::new(cargo)
        .args(["tree", "--offline", "--prefix", "none", "-f", "{p} {f}"])
        .args(args)
        .current_dir(root())
        .output()
        .expect("cargo tree runs");
    assert!(
        output.status.success(),
        "cargo tree {args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout)
        .lines()
        .map(|line| line.trim_end_matches(" (*)").to_string())
        .filter(|line| !line.is_empty())
        .collect()
}

/// The README's first command builds `tactbench`, its second `cargo test --workspace`.
/// When a crate of the first build gets other features in the second (a dev-dependency
/// asking for more), cargo compiles it and everything above it again: before the client
/// asked for its [`FEATURE_UNIFIERS`], that was arrow, parquet and zenoh, minutes on a
/// fresh machine.
#[test]
fn the_first_run_and_the_tests_build_shared_crates_with_the_same_features() {
    let run = resolved_features(&["-p", "tactbench", "-e", "normal,build"]);
    // The benchmarks' package too: `cargo test --workspace` builds none of its targets,
    // but its dev-dependencies' features are unified into the build all the same (a fresh
    // clone's tests compiled zenoh again when the client stopped asking for criterion's
    // regex-automata features).
    let test = resolved_features(&["--workspace", "-e", "normal,build,dev"]);
    let differing: Vec<&String> = run.difference(&test).collect();
    assert!(
        differing.is_empty(),
        "built with other features by `cargo test --workspace` than by `cargo run -p tactbench`: {differing:?}"
    );
}

#[test]
fn no_library_file_is_over_800_lines_outside_its_tests() {
    // Grow rooms by splitting them: a new part gets its own module.
    const MOST: usize = 800;
    let mut long = Vec::new();
    for relative in library_files() {
        let text = read(&relative);
        let code = code_lines(&text);
        let tests: usize = test_module_ranges(&code).iter().map(|r| r.len()).sum();
        let lines = code.len() - tests;
        if lines > MOST {
            long.push(format!("{relative}: {lines} lines"));
        }
    }
    assert!(
        long.is_empty(),
        "library files over {MOST} lines (split them):\n{}",
        long.join("\n")
    );
}

#[test]
fn the_planning_library_does_not_depend_on_the_bus() {
    // So that every planner builds without waiting for zenoh (ARCHITECTURE.md).
    let manifest = read("worker/Cargo.toml");
    let dependencies = manifest
        .split("[dependencies]")
        .nth(1)
        .and_then(|rest| rest.split("\n[").next())
        .expect("worker/Cargo.toml has dependencies");
    for crate_name in ["tactbench-bus", "zenoh", "tokio"] {
        let named = dependencies.lines().any(|l| {
            l.trim_start().starts_with(&format!("{crate_name} "))
                || l.trim_start().starts_with(&format!("{crate_name}."))
        });
        assert!(!named, "worker/Cargo.toml depends on {crate_name}");
    }
}

/// The end-to-end and planning suites are modules of one test binary each (`tests/e2e.rs`,
/// `worker/tests/planning.rs`), so cargo finds no suite by itself: a file of either folder
/// that its binary does not declare would never be compiled, and its tests never run.
#[test]
fn every_suite_file_is_a_module_of_its_test_binary() {
    let mut missing = Vec::new();
    for (folder, binary) in [("tests", "e2e.rs"), ("worker/tests", "planning.rs")] {
        let declared = read(&format!("{folder}/{binary}"));
        for entry in std::fs::read_dir(root().join(folder)).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            let module = if path.is_dir() && path.join("mod.rs").is_file() {
                name.clone()
            } else if let Some(stem) = name.strip_suffix(".rs") {
                stem.to_string()
            } else {
                continue;
            };
            if format!("{module}.rs") != binary && !declared.contains(&format!("mod {module};")) {
                missing.push(format!(
                    "{folder}/{name} (no `mod {module};` in {folder}/{binary})"
                ));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "suites no test binary builds:\n{}",
        missing.join("\n")
    );
}
