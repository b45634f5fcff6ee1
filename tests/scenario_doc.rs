//! docs/scenario.md lists exactly the keys the parser accepts, table by table. The code's
//! key lists come from the parser itself: a probe key is rejected with "expected one of …".

#![allow(clippy::unwrap_used, missing_docs)]

use std::collections::BTreeSet;
use std::path::Path;

use mvis_test_support::repo_path;

/// The keys the parser accepts for a table, from the error of an unknown probe key.
fn code_keys(isolator: bool, toml_text: &str) -> BTreeSet<String> {
    let p = Path::new("probe.toml");
    let err = if isolator {
        mvis_model::IsolatorScenario::from_toml(p, toml_text)
            .unwrap_err()
            .to_string()
    } else {
        mvis_model::DamperScenario::from_toml(p, toml_text)
            .unwrap_err()
            .to_string()
    };
    let tail = err
        .split("expected one of ")
        .nth(1)
        .unwrap_or_else(|| panic!("no key list in: {err}"));
    // The list is one line; a hint may follow it.
    tail.lines()
        .next()
        .unwrap_or_default()
        .split(',')
        .map(|s| s.trim().trim_matches('`').trim().to_string())
        .filter(|s| !s.is_empty())
        .collect()
}

/// The keys listed in the doc table under `heading`.
fn doc_keys(doc: &str, heading: &str) -> BTreeSet<String> {
    let start = doc
        .find(&format!("### {heading}\n"))
        .unwrap_or_else(|| panic!("docs/scenario.md lacks `### {heading}`"));
    doc[start..]
        .lines()
        .skip(1)
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .skip(2)
        .filter_map(|l| l.split('|').nth(1))
        .map(|c| c.trim().trim_matches('`').to_string())
        .collect()
}

#[test]
fn every_documented_table_matches_the_parser() {
    let doc = std::fs::read_to_string(repo_path("docs/scenario.md")).unwrap();
    let probe = "zz_probe = 1";
    let cases: &[(&str, bool, String)] = &[
        ("top level (damper)", false, probe.to_string()),
        ("`[damper]`", false, format!("[damper]\n{probe}")),
        ("`[[case]]`", false, format!("[[case]]\n{probe}")),
        ("`[time_domain]`", false, format!("[time_domain]\n{probe}")),
        ("top level (isolator)", true, probe.to_string()),
        ("`[payload]`", true, format!("[payload]\n{probe}")),
        ("`[hexapod]`", true, format!("[hexapod]\n{probe}")),
        ("`[strut]`", true, format!("[strut]\n{probe}")),
        (
            "`[[strut.override]]`",
            true,
            format!("[[strut.override]]\n{probe}"),
        ),
        ("`[base]`", true, format!("[base]\n{probe}")),
        ("`[simulation]`", true, format!("[simulation]\n{probe}")),
        ("`[disturbance]`", true, format!("[disturbance]\n{probe}")),
        (
            "`[disturbance.rotor]`",
            true,
            format!("[disturbance.rotor]\n{probe}"),
        ),
        (
            "`[disturbance.gimbal]`",
            true,
            format!("[disturbance.gimbal]\n{probe}"),
        ),
        (
            "`[disturbance.imbalance]`",
            true,
            format!("[disturbance.imbalance]\n{probe}"),
        ),
        (
            "`[[disturbance.harmonic]]`",
            true,
            format!("[[disturbance.harmonic]]\n{probe}"),
        ),
        (
            "`[disturbance.broadband]`",
            true,
            format!("[disturbance.broadband]\n{probe}"),
        ),
        (
            "`[transmissibility]`",
            true,
            format!("[transmissibility]\n{probe}"),
        ),
        ("`[recording]`", true, format!("[recording]\n{probe}")),
        ("`[[sensor]]`", true, format!("[[sensor]]\n{probe}")),
    ];
    for (heading, isolator, text) in cases {
        let code = code_keys(*isolator, text);
        let doc = doc_keys(&doc, heading);
        assert_eq!(
            doc, code,
            "docs/scenario.md `### {heading}` drifted from the parser"
        );
    }
}
