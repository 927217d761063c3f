//! Data flows one way, at three levels. Between the crates: each depends only on the layers
//! below it (`irrgrad-math` ← `irrgrad` ← `irrgrad-cli`), in every dependency table of its
//! `Cargo.toml`. Inside each crate: no module imports one that imports it back, among the
//! top-level modules (`src/X.rs` or `src/X/`) and among the sibling files of each folder (a
//! folder's `mod.rs` naming its children is not an import). An import is any `crate::` path in
//! code (comments and doc links left out); `super::` paths between siblings count too.
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("read src") {
        let path = entry.expect("dir entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The file's code without comments (line comments, doc comments and block comments).
fn code_of(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find("/*") {
        out.push_str(&rest[..i]);
        rest = rest[i..].find("*/").map_or("", |j| &rest[i + j + 2..]);
    }
    out.push_str(rest);
    out.lines().map(|l| l.split("//").next().unwrap_or("")).collect::<Vec<_>>().join("\n")
}

/// The first path segments after each `prefix` in `code`, with `use prefix{a, b::c}` groups
/// expanded to `a`, `b`.
fn targets(code: &str, prefix: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let ident = |s: &str| s.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect::<String>();
    let mut rest = code;
    while let Some(i) = rest.find(prefix) {
        let before = rest[..i].chars().next_back();
        let after = &rest[i + prefix.len()..];
        rest = after;
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
            continue;
        }
        if let Some(group) = after.strip_prefix('{') {
            let body = &group[..group.find('}').unwrap_or(group.len())];
            out.extend(body.split(',').map(|s| ident(s.trim())).filter(|s| !s.is_empty()));
        } else {
            let name = ident(after);
            if !name.is_empty() {
                out.insert(name);
            }
        }
    }
    out
}

/// The strongly connected sets of more than one node (Tarjan's algorithm).
fn cycles(graph: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct State<'g> {
        graph: &'g BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'g str, usize>,
        low: BTreeMap<&'g str, usize>,
        stack: Vec<&'g str>,
        on_stack: BTreeSet<&'g str>,
        found: Vec<Vec<String>>,
    }
    fn visit<'g>(s: &mut State<'g>, v: &'g str) {
        let n = s.index.len();
        s.index.insert(v, n);
        s.low.insert(v, n);
        s.stack.push(v);
        s.on_stack.insert(v);
        for w in s.graph.get(v).into_iter().flatten() {
            let w = w.as_str();
            if !s.graph.contains_key(w) {
                continue;
            }
            if !s.index.contains_key(w) {
                visit(s, w);
                let low = s.low[v].min(s.low[w]);
                s.low.insert(v, low);
            } else if s.on_stack.contains(w) {
                let low = s.low[v].min(s.index[w]);
                s.low.insert(v, low);
            }
        }
        if s.low[v] == s.index[v] {
            let mut set = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack.remove(w);
                set.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if set.len() > 1 {
                set.sort();
                s.found.push(set);
            }
        }
    }
    let mut s = State {
        graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        found: Vec::new(),
    };
    for v in graph.keys() {
        if !s.index.contains_key(v.as_str()) {
            visit(&mut s, v);
        }
    }
    s.found
}

/// The import graphs of `src`: top-level modules, and each folder's sibling files.
fn graphs(src: &Path) -> BTreeMap<String, BTreeMap<String, BTreeSet<String>>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mut out: BTreeMap<String, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for file in files {
        let rel = file.strip_prefix(src).expect("under src");
        let parts: Vec<String> = rel.with_extension("").iter().map(|p| p.to_string_lossy().into_owned()).collect();
        if matches!(parts[0].as_str(), "main" | "lib") {
            continue;
        }
        let code = code_of(&std::fs::read_to_string(&file).expect("read a source file"));
        let top = out.entry("top-level modules".into()).or_default().entry(parts[0].clone()).or_default();
        top.extend(targets(&code, "crate::").into_iter().filter(|t| *t != parts[0]));
        // Siblings: a file `a/b/c.rs` and the other files of `a/b/`, by `crate::a::b::x` or `super::x`.
        if parts.len() >= 2 && parts.last().is_some_and(|p| p != "mod") {
            let folder = parts[..parts.len() - 1].join("/");
            let own = parts.last().cloned().unwrap_or_default();
            let prefix = format!("crate::{}::", parts[..parts.len() - 1].join("::"));
            let mut siblings = targets(&code, &prefix);
            siblings.extend(targets(&code, "super::"));
            siblings.remove(&own);
            out.entry(format!("files of src/{folder}")).or_default().entry(own).or_default().extend(siblings);
        }
    }
    out
}

/// The workspace's crates, lowest layer first: a crate may depend only on those before it.
const LAYERS: [&str; 3] = ["irrgrad-math", "irrgrad", "irrgrad-cli"];

/// The repository root (the crates are `crates/NAME` below it).
fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).ancestors().nth(2).expect("crates/NAME").to_path_buf()
}

/// The packages a manifest depends on, in any dependency table (`[dependencies]`,
/// `[dev-dependencies]`, `[build-dependencies]`, `[target.'…'.dependencies]`): each entry's key,
/// or its `package = "…"` where it renames one.
fn dependencies(manifest: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut in_table = false;
    for line in manifest.lines().map(|l| l.split('#').next().unwrap_or("").trim()) {
        if let Some(header) = line.strip_prefix('[') {
            let header = header.trim_end_matches(']');
            in_table = header.ends_with("dependencies") && !header.starts_with("workspace");
            continue;
        }
        let Some((key, value)) = line.split_once('=').filter(|_| in_table) else { continue };
        let key = key.trim().split('.').next().unwrap_or("").trim_matches('"').to_string();
        let renamed = value.split_once("package").and_then(|(_, rest)| rest.split('"').nth(1));
        out.insert(renamed.map_or(key, str::to_string));
    }
    out
}

/// `crate -> dependency` for each dependency on a crate of the same or a higher layer.
fn upward_dependencies(manifests: &[(&str, String)]) -> Vec<String> {
    let layer = |name: &str| LAYERS.iter().position(|l| *l == name);
    let mut found = Vec::new();
    for (name, manifest) in manifests {
        let own = layer(name).expect("a crate of the workspace");
        for dep in dependencies(manifest) {
            if layer(&dep).is_some_and(|l| l >= own) {
                found.push(format!("{name} -> {dep}"));
            }
        }
    }
    found
}

#[test]
fn each_crate_depends_only_on_the_layers_below_it() {
    let manifests: Vec<(&str, String)> = LAYERS
        .iter()
        .map(|name| {
            let path = repo_root().join("crates").join(name).join("Cargo.toml");
            (*name, std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        })
        .collect();
    assert!(dependencies(&manifests[1].1).contains("irrgrad-math"), "the scan misses the renderer's dependencies");
    let found = upward_dependencies(&manifests);
    assert!(found.is_empty(), "dependencies on the same or a higher layer:\n{}", found.join("\n"));
}

#[test]
fn the_manifest_scan_finds_an_upward_dependency() {
    let math = "[package]\nname = \"irrgrad-math\"\n[dependencies]\nglam.workspace = true\n\
                [dev-dependencies]\nrenderer = { package = \"irrgrad\", path = \"../irrgrad\" } # tests\n";
    let renderer = "[dependencies]\nirrgrad-math = { path = \"../irrgrad-math\" }\n\
                    [target.'cfg(unix)'.dependencies]\nirrgrad-cli.workspace = true\n";
    let cli = "[dependencies]\nirrgrad.workspace = true\nirrgrad-math.workspace = true\n";
    let manifests =
        [("irrgrad-math", math.to_string()), ("irrgrad", renderer.to_string()), ("irrgrad-cli", cli.into())];
    assert_eq!(upward_dependencies(&manifests), ["irrgrad-math -> irrgrad", "irrgrad -> irrgrad-cli"]);
}

#[test]
fn no_module_imports_one_that_imports_it_back() {
    let mut found = Vec::new();
    for name in LAYERS {
        let graphs = graphs(&repo_root().join("crates").join(name).join("src"));
        let modules = graphs.get("top-level modules").map_or(0, BTreeMap::len);
        assert!(modules >= 5, "{name}: the scan found too few modules: {:?}", graphs.keys());
        for (level, graph) in &graphs {
            for set in cycles(graph) {
                found.push(format!("{name}: {level}: {}", set.join(" <-> ")));
            }
        }
    }
    assert!(found.is_empty(), "import cycles:\n{}", found.join("\n"));
}

#[test]
fn the_scan_finds_a_cycle_when_there_is_one() {
    let dir = tempfile::tempdir().expect("temp dir");
    let src = dir.path();
    std::fs::create_dir_all(src.join("scene")).unwrap();
    std::fs::write(src.join("lib.rs"), "pub mod scene; pub mod film;").unwrap();
    std::fs::write(src.join("film.rs"), "use crate::scene::Shape; // crate::tile in a comment\n").unwrap();
    std::fs::write(src.join("scene/mod.rs"), "mod a; mod b;\n").unwrap();
    std::fs::write(src.join("scene/a.rs"), "use super::b::B;\nfn f() -> crate::film::Film { todo!() }\n").unwrap();
    std::fs::write(src.join("scene/b.rs"), "use crate::scene::{a::A, mod_x};\n").unwrap();
    let graphs = graphs(src);
    assert_eq!(cycles(&graphs["top-level modules"]), vec![vec!["film".to_string(), "scene".to_string()]]);
    assert_eq!(cycles(&graphs["files of src/scene"]), vec![vec!["a".to_string(), "b".to_string()]]);
}
