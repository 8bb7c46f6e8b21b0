//! Every `cabwipe` command line the README shows (in its `sh` code blocks) names a subcommand the
//! CLI has and only flags that subcommand accepts — read from the CLI's own `--help`, so a flag
//! renamed in the code and not in the README (or the other way round) fails here.

mod common;
use common::*;
use std::collections::BTreeMap;

/// (subcommand words, flags) of every `cabwipe …` command in the README's `sh` blocks.
fn readme_commands() -> Vec<(Vec<String>, Vec<String>, String)> {
    let text = std::fs::read_to_string(root().join("README.md")).unwrap();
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
