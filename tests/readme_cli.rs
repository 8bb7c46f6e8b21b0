//! Every `cabwipe` command line the README shows (in its `sh` code blocks) names a subcommand the
//! CLI has and only flags that subcommand accepts — read from the CLI's own `--help`, so a flag
//! renamed in the code and not in the README (or the other way round) fails here.

use crate::common::*;
use std::collections::BTreeMap;

/// (subcommand words, flags) of every `cabwipe …` command in the `sh` blocks of the README and
/// of the pages under docs/.
fn readme_commands() -> Vec<(Vec<String>, Vec<String>, String)> {
    let mut text = std::fs::read_to_string(root().join("README.md")).unwrap();
    let mut pages: Vec<_> = std::fs::read_dir(root().join("docs"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    pages.sort();
    for p in pages {
        text.push('\n');
        text.push_str(&std::fs::read_to_string(p).unwrap());
    }
    let mut out = Vec::new();
    let mut in_sh = false;
    for line in text.lines() {
        let t = line.trim_start();
        if t.starts_with("```") {
            in_sh = !in_sh && (t == "```sh" || t == "```bash");
            continue;
        }
        if !in_sh {
            continue;
        }
        // Each command of the line: after `cabwipe ` (a path to the binary included), up to a
        // pipe, `&&`, `;` or a comment.
        let mut rest = t;
        while let Some(i) = rest.find("cabwipe ") {
            let before = &rest[..i];
            rest = &rest[i + "cabwipe ".len()..];
            // `cargo run -p cabwipe-…`, `cabwipe-foo` and paths ending in other names are not it.
            if before.ends_with('-') || before.ends_with('_') || before.ends_with("-p ") {
                continue;
            }
            let end = ["|", "&&", ";", " #"].iter().filter_map(|s| rest.find(s)).min().unwrap_or(rest.len());
            let cmd = &rest[..end];
            let words: Vec<String> = cmd
                .split_whitespace()
                .take_while(|w| {
                    // Subcommands are lower-case words, with digits (`ros2`, `ros2-views`).
                    w.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-' || c == '_')
                        && !w.starts_with('-')
                })
                .map(String::from)
                .collect();
            let flags: Vec<String> = cmd
                .split(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
                .filter(|w| w.starts_with("--") && w.len() > 2)
                .map(String::from)
                .collect();
            if !words.is_empty() {
                out.push((words, flags, cmd.trim().to_string()));
            }
        }
    }
    out
}

#[test]
fn every_command_and_flag_the_readme_shows_is_accepted() {
    let _turn = busy_turn();
    let commands = readme_commands();
    assert!(commands.len() >= 14, "the README's command summary was not found: {commands:?}");
    let mut help: BTreeMap<Vec<String>, String> = BTreeMap::new();
    let mut wrong = Vec::new();
    for (words, flags, cmd) in &commands {
        // The longest prefix of the words that is a subcommand (the rest are arguments).
        let mut path = words.clone();
        let text = loop {
            if let Some(h) = help.get(&path) {
                break Some(h.clone());
            }
            let mut args: Vec<&str> = path.iter().map(String::as_str).collect();
            args.push("--help");
            let o = cabwipe(&args);
            if o.status.success() && !path.is_empty() {
                help.insert(path.clone(), stdout(&o));
                break Some(stdout(&o));
            }
            if path.len() <= 1 {
                break None;
            }
            path.pop();
        };
        let Some(text) = text else {
            wrong.push(format!("`cabwipe {cmd}`: no subcommand `{}`", words[0]));
            continue;
        };
        for f in flags {
            let known = text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '-')).any(|w| w == f);
            if !known && f != "--help" {
                wrong.push(format!("`cabwipe {cmd}`: `cabwipe {}` has no {f}", path.join(" ")));
            }
        }
    }
    assert!(wrong.is_empty(), "README commands the CLI does not accept:\n{}", wrong.join("\n"));
}

/// The README's table of the built-in components' ports: (component, input port, output port,
/// service, type), one row per port.
fn readme_ports() -> Vec<(String, String, String, String, String)> {
    let text = std::fs::read_to_string(root().join("README.md")).unwrap();
    let start = text.find("| component | input port ← service |").expect("the README's ports table");
    let cells = |l: &str| l.trim().trim_matches('|').split('|').map(|c| c.trim().replace('`', "")).collect::<Vec<_>>();
    let mut rows = Vec::new();
    for line in text[start..].lines().skip(2).take_while(|l| l.starts_with('|')) {
        let c = cells(line);
        assert_eq!(c.len(), 4, "ports table row `{line}`");
        let (input, output) = (c[1].split_once(" ← "), c[2].split_once(" → "));
        let (port, service, dir) = match (input, output) {
            (Some((p, s)), None) => (p.to_string(), s.to_string(), "in"),
            (None, Some((p, s))) => (p.to_string(), s.to_string(), "out"),
            _ => panic!("ports table row `{line}`: one of input or output"),
        };
        rows.push((c[0].clone(), dir.to_string(), port, service, c[3].clone()));
    }
    rows
}

/// The ports table lists exactly what `cabwipe graph --json` says the graph has, and every
/// output it names is accepted as a node's input by the manifest's wiring check.
#[test]
fn the_readme_ports_table_is_the_graphs_and_each_output_can_be_wired() {
    let _turn = busy_turn();
    let o = cabwipe(&["graph", "--json", "launch/baxter_spiral.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let mut graph = Vec::new();
    for c in v["components"].as_array().unwrap() {
        let name = c["name"].as_str().unwrap().to_string();
        for (dir, key) in [("in", "inputs"), ("out", "outputs")] {
            for p in c[key].as_array().unwrap() {
                let port = p["port"].as_str().unwrap();
                let port = if dir == "out" { format!("{name}.{port}") } else { port.to_string() };
                let (s, t) = (p["service"].as_str().unwrap(), p["type"].as_str().unwrap());
                graph.push((name.clone(), dir.to_string(), port, s.to_string(), t.to_string()));
            }
        }
    }
    let table = readme_ports();
    assert_eq!(table, graph, "README's ports table against `cabwipe graph --json launch/baxter_spiral.toml`");
    // Each output reference, wired into a node of the example manifest, validates; a misspelt one does not.
    let dir = scratch("readme_ports");
    let text = std::fs::read_to_string(root().join("launch/baxter_spiral.toml")).unwrap();
    let urdf = format!("urdf = {:?}", root().join("robots/baxter.urdf").display().to_string());
    let text = text.replace("urdf = \"../robots/baxter.urdf\"", &urdf);
    let outputs: Vec<_> = table.iter().filter(|r| r.1 == "out").collect();
    assert!(outputs.len() >= 10, "{outputs:?}");
    for (i, r) in outputs.iter().enumerate() {
        for (reference, ok) in [(r.2.clone(), true), (format!("{}x", r.2), false)] {
            let node = format!(
                "\n[[launch.node]]\nname = \"probe\"\ncommand = [\"sh\", \"-c\", \"sleep 1\"]\ninputs = {{ x = \"{reference}\" }}\noutputs = {{ y = \"{}\" }}\n",
                r.4
            );
            let m = write(&dir, &format!("m{i}_{ok}.toml"), &format!("{text}{node}"));
            let o = cabwipe(&["validate", m.to_str().unwrap()]);
            assert_eq!(o.status.success(), ok, "a node wired from `{reference}`: {}", stderr(&o));
        }
    }
}

/// `docs/manifest.md` is what `cabwipe manifest-reference` generates from the code on the
/// shipped manifests (as its header says to run it): a key, default, doc or range changed in
/// the code and not regenerated fails here.
#[test]
fn the_manifest_reference_is_generated_from_the_code() {
    let _turn = busy_turn();
    // The shipped manifests must validate, and one names the example node's binary.
    build_example_node();
    let mut args = vec!["manifest-reference".to_string()];
    for dir in ["launch", "launch/*"] {
        let mut v: Vec<String> = Vec::new();
        let pattern_dirs: Vec<std::path::PathBuf> = if dir == "launch" {
            vec![root().join("launch")]
        } else {
            let mut d: Vec<_> = std::fs::read_dir(root().join("launch"))
                .unwrap()
                .flatten()
                .map(|e| e.path())
                .filter(|p| p.is_dir())
                .collect();
            d.sort();
            d
        };
        for d in pattern_dirs {
            for e in std::fs::read_dir(&d).unwrap().flatten() {
                let p = e.path();
                if p.extension().is_some_and(|x| x == "toml") {
                    v.push(p.strip_prefix(root()).unwrap().display().to_string());
                }
            }
        }
        // As the shell expands `launch/*.toml launch/*/*.toml`: each pattern's matches sorted.
        v.sort();
        args.extend(v);
    }
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = cabwipe(&refs);
    assert!(o.status.success(), "{}", stderr(&o));
    let want = std::fs::read_to_string(root().join("docs/manifest.md")).unwrap();
    assert!(
        stdout(&o) == want,
        "docs/manifest.md differs from the code's reference: regenerate it with\n  cargo run --release -- manifest-reference launch/*.toml launch/*/*.toml > docs/manifest.md"
    );
}

/// `docs/cli.md` is every command's `--help` as the CLI renders it now.
#[test]
fn the_cli_reference_is_the_clis_own_help() {
    let _turn = busy_turn();
    let o = cabwipe(&["cli-reference"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let want = std::fs::read_to_string(root().join("docs/cli.md")).unwrap();
    assert!(
        stdout(&o) == want,
        "docs/cli.md differs from the CLI's help: regenerate it with\n  cargo run --release -- cli-reference > docs/cli.md"
    );
    // Every subcommand the README's command summary shows has its section.
    // (The words after a command may be a value: `sdk python`.)
    for (words, _, line) in readme_commands() {
        let has = (1..=words.len()).any(|n| want.contains(&format!("## `cabwipe {}`\n", words[..n].join(" "))));
        assert!(has, "`{line}`: no section for it in docs/cli.md");
    }
}

/// Every file of the repository a cross-reference may sit in (messages, manifests, docs).
fn referring_files() -> Vec<std::path::PathBuf> {
    fn walk(d: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            if p.is_dir() && !name.starts_with('.') && name != "target" {
                walk(&p, out);
            } else if ["rs", "toml", "md", "py", "sh"].iter().any(|x| name.ends_with(&format!(".{x}"))) {
                out.push(p);
            }
        }
    }
    let mut v = Vec::new();
    walk(&root(), &mut v);
    v
}

/// The headings of a Markdown file, as written and as GitHub's anchors.
fn headings(file: &str) -> Vec<(String, String)> {
    let text = std::fs::read_to_string(root().join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
    let mut in_code = false;
    let mut out = Vec::new();
    for l in text.lines() {
        if l.starts_with("```") {
            in_code = !in_code;
        }
        if in_code || !l.starts_with('#') {
            continue;
        }
        let h = l.trim_start_matches('#').trim().to_string();
        let anchor: String = h
            .to_lowercase()
            .chars()
            .filter(|c| c.is_alphanumeric() || *c == ' ' || *c == '-' || *c == '_')
            .map(|c| if c == ' ' { '-' } else { c })
            .collect();
        out.push((h, anchor));
    }
    out
}

/// A reference to a section by name (`README, "Connecting hardware"`, `docs/hardware.md:
/// "Connecting a Baxter"`) or by link (`docs/hardware.md#connecting-a-baxter`) names a heading
/// that exists: moving a chapter without mending what points to it fails here.
#[test]
fn every_reference_to_a_section_finds_it() {
    let _turn = busy_turn();
    let mut wrong = Vec::new();
    let mut seen = 0;
    for f in referring_files() {
        let text = std::fs::read_to_string(&f).unwrap_or_default();
        let here = f.strip_prefix(root()).unwrap().display().to_string();
        let dir = std::path::Path::new(&here).parent().unwrap().to_path_buf();
        for (i, line) in text.lines().enumerate() {
            // By name: README or docs/<page>.md, then `,`/`:`/`'s`, then the quoted heading.
            for doc in ["README", "docs/"] {
                let mut rest = line;
                while let Some(k) = rest.find(doc) {
                    let after = &rest[k..];
                    rest = &rest[k + doc.len()..];
                    let (file, tail) = match doc {
                        "README" => {
                            ("README.md".to_string(), after.trim_start_matches("README").trim_start_matches(".md"))
                        }
                        _ => {
                            let end = after.find(".md").map(|e| e + 3).unwrap_or(0);
                            if end == 0 || after[..end].contains(' ') {
                                continue;
                            }
                            (after[..end].to_string(), &after[end..])
                        }
                    };
                    let tail = tail.trim_start_matches([',', ':']).trim_start_matches("'s").trim_start();
                    let tail = tail.strip_prefix('\\').unwrap_or(tail);
                    let Some(q) = tail.strip_prefix('"') else { continue };
                    let name: String = q.chars().take_while(|c| *c != '"' && *c != '\\').collect();
                    if name.is_empty() || name.ends_with(' ') || !name.chars().next().unwrap().is_uppercase() {
                        continue;
                    }
                    seen += 1;
                    if !headings(&file).iter().any(|(h, _)| h.starts_with(&name)) {
                        wrong.push(format!("{here}:{}: {file} has no section \"{name}\"", i + 1));
                    }
                }
            }
            // By link, in Markdown: ](path.md#anchor), relative to the file.
            let mut rest = if here.ends_with(".md") { line } else { "" };
            while let Some(k) = rest.find("](") {
                rest = &rest[k + 2..];
                let target: String = rest.chars().take_while(|c| *c != ')').collect();
                if target.starts_with("http") || target.starts_with('#') || target.contains(' ') {
                    continue;
                }
                let file_part = target.split('#').next().unwrap_or("");
                if !root().join(&dir).join(file_part).exists() {
                    wrong.push(format!("{here}:{}: the link's file {file_part} does not exist", i + 1));
                    continue;
                }
                let Some((path, anchor)) = target.split_once(".md#") else { continue };
                let file = dir.join(format!("{path}.md"));
                let file = file.display().to_string().replace("docs/../", "");
                seen += 1;
                if !headings(&file).iter().any(|(_, a)| a == anchor) {
                    wrong.push(format!("{here}:{}: {file} has no anchor #{anchor}", i + 1));
                }
            }
        }
    }
    assert!(seen > 30, "only {seen} references found: the scan is broken");
    assert!(wrong.is_empty(), "references to sections that do not exist:\n{}", wrong.join("\n"));
}
