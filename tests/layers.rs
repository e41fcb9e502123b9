//! The library's layers (docs/ARCHITECTURE.md): every top-level module of `src/` may
//! use only the modules of the layers below its own, so that the dependencies run one
//! way. This test reads every `crate::…` path in the non-test code of `src/` and fails
//! on one that points up or sideways; it also checks that the offline tools replay logs
//! without the simulation or the run protocol.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The layers, lowest first; a module may use the modules of every lower layer.
const LAYERS: &[&[&str]] = &[
    &["mesh", "krylov", "lattice", "plot", "wall"],
    &["flow", "stokes"],
    &["membrane"],
    &["sim", "analysis"],
    &["config"],
    &["protocol"],
    &["log"],
    &["sweep"],
    &["cli"],
];

/// What the offline tools (`tools/`) must not use: they replay logs, never simulate.
const NOT_IN_TOOLS: &[&str] = &["sim", "protocol"];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of a file without its unit tests and comments: `(line number, line)`.
fn code_lines(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut lines = text.lines().enumerate().peekable();
    while let Some((i, line)) = lines.next() {
        let t = line.trim_start();
        if t.starts_with("#[cfg(test)]") {
            // the unit tests close the file in this code base
            if lines
                .peek()
                .is_some_and(|(_, l)| l.trim_start().starts_with("mod tests"))
            {
                break;
            }
            continue;
        }
        if t.starts_with("//") {
            continue;
        }
        let code = match line.find("//") {
            Some(k) => &line[..k],
            None => line,
        };
        out.push((i + 1, code.to_string()));
    }
    out
}

/// Every `prefix::module` a file's code names, with the line it is on. A `use
/// prefix::{a, b::c}` group counts each of its modules.
fn used_modules(text: &str, prefix: &str) -> Vec<(usize, String)> {
    let lines = code_lines(text);
    let joined: Vec<(usize, char)> = lines
        .iter()
        .flat_map(|(n, l)| l.chars().chain(std::iter::once('\n')).map(move |c| (*n, c)))
        .collect();
    let text: String = joined.iter().map(|(_, c)| c).collect();
    let line_at = |byte: usize| joined[text[..byte].chars().count()].0;
    let needle = format!("{prefix}::");
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(k) = text[from..].find(&needle) {
        let at = from + k;
        from = at + needle.len();
        let boundary = at == 0 || !text[..at].ends_with(|c: char| c.is_alphanumeric() || c == '_');
        if !boundary {
            continue;
        }
        let rest = &text[from..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for item in group[..end].split(',') {
                let name: String = item
                    .trim()
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if !name.is_empty() {
                    out.push((line_at(at), name));
                }
            }
        } else {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            out.push((line_at(at), name));
        }
    }
    out
}

#[test]
fn every_module_uses_only_the_layers_below_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut violations = Vec::new();
    let mut edges: BTreeMap<(String, String), usize> = BTreeMap::new();
    for file in &files {
        let rel = file.strip_prefix(&src).expect("under src");
        let parts: Vec<String> = rel
            .iter()
            .map(|p| p.to_string_lossy().trim_end_matches(".rs").to_string())
            .collect();
        let module = parts[0].clone();
        if module == "lib" || module == "bin" || parts.last().is_some_and(|p| p == "tests") {
            continue;
        }
        let Some(own) = layer_of(&module) else {
            violations.push(format!(
                "src/{}: module `{module}` is in no layer of LAYERS",
                rel.display()
            ));
            continue;
        };
        let text = std::fs::read_to_string(file).expect("readable");
        for (line, used) in used_modules(&text, "crate") {
            if used == module {
                continue;
            }
            *edges.entry((module.clone(), used.clone())).or_default() += 1;
            match layer_of(&used) {
                Some(l) if l < own => {}
                Some(l) => violations.push(format!(
                    "src/{}:{line}: `{module}` (layer {own}) uses `crate::{used}` (layer {l}), which is not below it",
                    rel.display()
                )),
                None => violations.push(format!(
                    "src/{}:{line}: `crate::{used}` is in no layer of LAYERS",
                    rel.display()
                )),
            }
        }
    }
    println!("module dependencies (uses): {edges:?}");
    assert!(
        edges.len() > 20,
        "the scan found too few dependencies: {edges:?}"
    );
    assert!(
        violations.is_empty(),
        "layering violated:\n{}",
        violations.join("\n")
    );
}

#[test]
fn the_offline_tools_neither_simulate_nor_run_the_protocol() {
    let tools = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools");
    let mut files = Vec::new();
    rust_files(&tools, &mut files);
    assert!(files.len() >= 4, "{files:?}");
    let mut violations = Vec::new();
    for file in &files {
        let text = std::fs::read_to_string(file).expect("readable");
        for (line, used) in used_modules(&text, "vesipair") {
            if NOT_IN_TOOLS.contains(&used.as_str()) {
                violations.push(format!("{}:{line}: uses vesipair::{used}", file.display()));
            }
        }
    }
    assert!(violations.is_empty(), "{}", violations.join("\n"));
}

#[test]
fn the_scan_sees_use_groups_paths_and_skips_comments_and_tests() {
    let text = "use crate::{mesh::Vec3, sim};\n// crate::log in a comment\nfn f() { crate::flow::add_shear(); }\n#[cfg(test)]\nmod tests {\n    use crate::sweep;\n}\n";
    let used: Vec<String> = used_modules(text, "crate")
        .into_iter()
        .map(|(_, m)| m)
        .collect();
    assert_eq!(used, ["mesh", "sim", "flow"]);
}
