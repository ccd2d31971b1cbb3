//! `graphsim report` and `simulate --report` end to end: the file is self-contained, holds
//! exactly the CSV's numbers, the graph and every mode's equations, and bad paths are
//! refused before anything runs. (The browser checks are `report_browser.rs`.)

mod common;

use common::{run, scratch};
use std::io::Read as _;

/// The text between `<script ... id="{id}">` and its `</script>`.
fn script<'a>(html: &'a str, id: &str) -> &'a str {
    let start = html.find(&format!("id=\"{id}\">")).expect("the script") + id.len() + 6;
    &html[start..start + html[start..].find("</script>").expect("its end")]
}

fn unbase64(text: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    };
    let clean: Vec<u8> = text.bytes().filter(|c| !c.is_ascii_whitespace()).collect();
    let mut out = Vec::new();
    for chunk in clean.chunks(4) {
        let n = chunk
            .iter()
            .enumerate()
            .filter(|(_, c)| **c != b'=')
            .fold(0u32, |n, (k, c)| n | u32::from(value(*c)) << (18 - 6 * k));
        let bytes = chunk.iter().filter(|c| **c != b'=').count() - 1;
        out.extend_from_slice(&n.to_be_bytes()[1..=bytes]);
    }
    out
}

/// The page's decoding, written again: inflate, unshuffle the byte planes, undo the XOR.
fn columns(html: &str) -> Vec<Vec<f64>> {
    let meta: serde_json::Value = serde_json::from_str(script(html, "run-meta")).expect("JSON");
    let (ncol, nrow) = (
        meta["columns"].as_u64().unwrap_or(0) as usize,
        meta["rows"].as_u64().unwrap_or(0) as usize,
    );
    let mut shuffled = Vec::new();
    flate2::read::ZlibDecoder::new(&unbase64(script(html, "run-data"))[..])
        .read_to_end(&mut shuffled)
        .expect("zlib");
    let count = ncol * nrow;
    assert_eq!(shuffled.len(), count * 8);
    (0..ncol)
        .map(|c| {
            let mut previous = 0u64;
            (0..nrow)
                .map(|r| {
                    let i = c * nrow + r;
                    let bytes: [u8; 8] = std::array::from_fn(|b| shuffled[b * count + i]);
                    previous ^= u64::from_le_bytes(bytes);
                    f64::from_bits(previous)
                })
                .collect()
        })
        .collect()
}

#[test]
fn the_report_holds_the_csv_numbers_the_graph_and_the_equations() {
    let dir = scratch("report");
    let (csv, html) = (dir.join("run.csv"), dir.join("run.html"));
    let out = run(&[
        "simulate",
        "torque_converter",
        "--scenario",
        "paper-forward",
        "--out",
        csv.to_str().unwrap(),
        "--report",
        html.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let page = std::fs::read_to_string(&html).unwrap();
    let table = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = table.lines().next().unwrap().split(',').collect();
    let decoded = columns(&page);
    assert_eq!(decoded.len(), header.len(), "t, every output, the mode");
    for (r, line) in table.lines().skip(1).enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        for (c, field) in fields.iter().enumerate().take(header.len() - 1) {
            let value: f64 = field.parse().unwrap();
            assert_eq!(
                decoded[c][r].to_bits(),
                value.to_bits(),
                "row {r}, {}",
                header[c]
            );
        }
    }
    // Self-contained: no external script, style or image.
    for fetch in ["src=\"http", "href=\"http", "<link ", "@import", "url(http"] {
        assert!(!page.contains(fetch), "{fetch}");
    }
    assert!(page.contains("uPlot") && page.contains("DecompressionStream"));
    assert_eq!(page.matches("<g class=\"edge\"").count(), 29);
    assert_eq!(page.matches("<details class=\"mode\"").count(), 4);
    assert_eq!(page.matches("<math display=\"block\">").count(), 4);
    for entry in [
        "data-source=\"rho*Sp\"",
        "data-source=\"rho*St\"",
        "data-source=\"rho*Ss\"",
    ] {
        assert!(page.contains(entry), "{entry}");
    }
}

#[test]
fn the_report_command_and_what_it_refuses() {
    let dir = scratch("report-command");
    let html = dir.join("msd.html");
    let out = run(&[
        "report",
        "rotational_msd",
        "--scenario",
        "step",
        "--out",
        html.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        std::fs::read_to_string(&html)
            .unwrap()
            .starts_with("<!DOCTYPE html>")
    );
    let png = dir.join("msd.png");
    let refused = run(&[
        "report",
        "rotational_msd",
        "--scenario",
        "step",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("a report is an .html file"));
    assert!(!png.exists());
    let refused = run(&[
        "report",
        "rotational_msd",
        "--scenario",
        "nope",
        "--out",
        html.to_str().unwrap(),
    ]);
    assert_eq!(refused.status.code(), Some(2));
    let large = dir.join("large.html");
    let refused = run(&[
        "--limit",
        "report_values=100",
        "report",
        "rotational_msd",
        "--scenario",
        "step",
        "--out",
        large.to_str().unwrap(),
    ]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("report_values"));
    assert!(!large.exists());
}

#[test]
fn a_model_file_just_written_gets_its_report() {
    let dir = scratch("report-file");
    let model = dir.join("my_disk.toml");
    let text = std::fs::read_to_string(common::root().join("models/rotational_msd.toml"))
        .unwrap()
        .replacen("name = \"rotational_msd\"", "name = \"my_disk\"", 1);
    std::fs::write(&model, text).unwrap();
    let (csv, html) = (dir.join("run.csv"), dir.join("run.html"));
    let out = run(&[
        "simulate",
        model.to_str().unwrap(),
        "--scenario",
        "step",
        "--out",
        csv.to_str().unwrap(),
        "--report",
        html.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("<h1>my_disk "));
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count() - 1;
    assert_eq!(columns(&page)[0].len(), rows);
    // The interpreted run's own equations: I θ'' = F − k θ − c θ' in the one mode.
    assert!(page.contains("data-source=\"I\""), "the inertia in M");
}
