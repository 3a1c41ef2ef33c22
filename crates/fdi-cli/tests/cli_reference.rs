//! docs/cli.md is the binary's --help, verbatim: regenerate it with scripts/cli-reference.sh.

use std::process::Command;

#[test]
fn docs_cli_md_matches_help() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/cli.md"))
        .expect("docs/cli.md");
    for cmd in [
        "",
        "simulate",
        "identify",
        "design",
        "synthesize",
        "monitor",
        "demo",
    ] {
        let mut c = Command::new(env!("CARGO_BIN_EXE_fdi"));
        if !cmd.is_empty() {
            c.arg(cmd);
        }
        let out = c.arg("--help").output().unwrap();
        assert!(out.status.success());
        let help = String::from_utf8(out.stdout).unwrap();
        let section = format!("```text\n{help}```");
        assert!(
            doc.contains(&section),
            "docs/cli.md is out of date for `fdi {cmd} --help`: run scripts/cli-reference.sh"
        );
    }
}
