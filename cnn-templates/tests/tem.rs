//! The CANDY `.tem` format on its own: written files read back the same, errors name their
//! line, and the fuzzer's finds round-trip. The library's 165 files are in candy.rs (a
//! workspace test).

use cnn_templates::TemFile;
use cnn_templates::tem::{Block, Entry, MatrixBlock};
use proptest::prelude::*;
use std::path::Path;

/// Inputs found by `cargo fuzz` (fuzz/fuzz_targets/tem.rs) that once broke the round trip.
#[test]
fn fuzzer_regressions_round_trip() {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/regressions"));
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let text = String::from_utf8_lossy(&std::fs::read(&path).unwrap()).to_string();
        if let Ok((file, _)) = TemFile::parse_lenient(&text) {
            assert_eq!(
                TemFile::parse_lenient(&file.write()).unwrap().0,
                file,
                "{}",
                path.display()
            );
        }
        n += 1;
    }
    assert!(n >= 1);
}

#[test]
fn errors_give_the_line_and_what_was_expected() {
    let e = TemFile::parse("neighborhood: 1\nfeedback:\n0 0 0\n0 1\n0 0 0\n").unwrap_err();
    assert_eq!(e.line, 4);
    assert!(e.expected.contains("3 entries"), "{e}");
    let e = TemFile::parse("% ok\nneighborhood: x\n").unwrap_err();
    assert_eq!(e.line, 2);
    let e = TemFile::parse("neighborhood: 1\ncurrent: abc\n").unwrap_err();
    assert_eq!((e.line, e.found.as_str()), (2, "abc"));
    let e = TemFile::parse("neighborhood: 1\nfeedback:\n0 0 0\n").unwrap_err();
    assert!(e.found.contains("end of the file"), "{e}");
    let e = TemFile::parse("1 2 3\n").unwrap_err();
    assert_eq!(e.line, 1);
    assert!(e.to_string().starts_with("line 1: expected a keyword"));
    let e = TemFile::parse("neighborhood: 1\ncurrent: NaN\n").unwrap_err();
    assert_eq!(e.line, 2);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn written_files_read_back_the_same(file in arbitrary_tem()) {
        let text = file.write();
        prop_assert_eq!(TemFile::parse(&text).unwrap(), file);
    }
}

fn arbitrary_entry() -> impl Strategy<Value = Entry> {
    prop_oneof![
        4 => (-1.0e6f64..1.0e6).prop_map(Entry::Number),
        1 => prop::sample::select(vec![0.0, -0.0, 0.5, -1.25, 1e-7, 3.0e10]).prop_map(Entry::Number),
        1 => "[a-d][0-9-]?".prop_map(Entry::Symbol),
    ]
}

fn arbitrary_tem() -> impl Strategy<Value = TemFile> {
    let block = (0usize..3).prop_flat_map(|r| {
        let side = 2 * r + 1;
        prop_oneof![
            (1usize..6).prop_map(Block::NrLayers),
            (1usize..6).prop_map(Block::Layer),
            (-100.0f64..100.0).prop_map(Block::Current),
            (
                prop::sample::select(vec!["feedback", "control", "nonlin_feedback"]),
                prop::option::of(1usize..5),
                prop::collection::vec(prop::collection::vec(arbitrary_entry(), side), side),
            )
                .prop_map(|(kind, from, rows)| {
                    let symbolic = rows.iter().flatten().any(|e| matches!(e, Entry::Symbol(_)));
                    Block::Matrix(MatrixBlock {
                        kind: kind.to_string(),
                        from,
                        header: None,
                        rows,
                        functions: if symbolic {
                            vec!["a 0 2 0.5 0 1 1".to_string()]
                        } else {
                            Vec::new()
                        },
                    })
                }),
        ]
        .prop_map(move |b| vec![Block::Neighborhood(r), b])
    });
    (
        prop::collection::vec("[A-Za-z:,() 0-9]{0,30}", 0..4),
        prop::collection::vec(block, 1..6),
    )
        .prop_map(|(comments, blocks)| {
            let blocks: Vec<Block> = blocks.into_iter().flatten().collect();
            // A note on every other layer line, as `LAYER 1  % active layer`.
            let notes = blocks
                .iter()
                .enumerate()
                .filter(|(i, b)| matches!(b, Block::Layer(_)) && i % 2 == 0)
                .map(|(i, _)| (i, "active layer".to_string()))
                .collect();
            TemFile {
                comments,
                blocks,
                notes,
                path: None,
            }
        })
}

/// A file that reads but says something that cannot be meant is an invalid file, named; a
/// construct the runner lacks is unsupported.
#[test]
fn file_defects_are_invalid_and_name_themselves() {
    use cnn_templates::TemplateError;
    let invalid = |text: &str, says: &str| {
        let file = TemFile::parse(text).unwrap_or_else(|e| panic!("{text}: {e}"));
        match file.sequence() {
            Err(TemplateError::InvalidFile { problem }) => {
                assert!(problem.contains(says), "{problem:?} should say {says:?}")
            }
            other => panic!("{text}: {other:?}"),
        }
    };
    let matrix = "neighborhood: 1\nnonlin_feedback:\n0 0 0\n0 a- 0\n0 0 0\n";
    invalid(
        &format!("{matrix}a 1 3 0 0 1 1\n"),
        "3 points announced, 4 numbers follow",
    );
    invalid(&format!("{matrix}b 1 2 0 0 1 1\n"), "symbol \"a\"");
    invalid(
        "neighborhood: 1\nnonlin_feedback:\n0 0 0\n0 a+ 0\n0 0 0\na 1 2 0 0 1 1\n",
        "must end in `-`",
    );
    invalid(
        "neighborhood: 1\ndelayed_feedback:\n0 0 0\n0 1 0\n0 0 0\n",
        "before any `delay`",
    );
    invalid(
        "label 1\ntemplate: 1\nnew\nneighborhood: 1\nfeedback:\n0 0 0\n0 1 0\n0 0 0\nloop: 2 3\n",
        "label \"2\"",
    );
    invalid(
        "neighborhood: 1\nnonlin_d:\nx*u#\nd d d\nd 0 d\nd d d\nd 0 1 0 1\n",
        "nonlin_d header",
    );
    let file =
        TemFile::parse("neighborhood: 1\nfeedback:\n0 0 0\n0 1 0\n0 0 0\nfrobnicate: 3\n").unwrap();
    assert!(matches!(
        file.sequence(),
        Err(TemplateError::Unsupported { feature }) if feature.contains("frobnicate")
    ));
    // A sequence asked for as one program is the caller's choice, not a missing feature.
    let sequence = "template: 1\nnew\nneighborhood: 1\nfeedback:\n0 0 0\n0 1 0\n0 0 0\n\
                    template: 2\nnew\nneighborhood: 1\nfeedback:\n0 0 0\n0 2 0\n0 0 0\n";
    let file = TemFile::parse(sequence).unwrap();
    assert_eq!(file.sequence().unwrap().stages.len(), 2);
    assert!(matches!(
        file.program(),
        Err(TemplateError::IsSequence { stages: 2 })
    ));
    let said = file.program().unwrap_err().to_string();
    assert!(
        said.contains("a sequence of 2 timed templates") && said.contains("TemFile::sequence"),
        "{said}"
    );
    // A linear reading of a file that gets its layers wrong names the defect.
    for (text, says) in [
        (
            "NrLayers: 1\nLAYER 0\nneighborhood: 1\nfeedback:\n0 0 0\n0 1 0\n0 0 0\n",
            "layer 0",
        ),
        (
            "NrLayers: 2\nneighborhood: 1\nfeedback:\n0 0 0\n0 1 0\n0 0 0\nLAYER 1\n",
            "before any layer",
        ),
    ] {
        let file = TemFile::parse(text).unwrap();
        assert!(
            matches!(file.linear_layers(), Err(TemplateError::InvalidFile { ref problem }) if problem.contains(says)),
            "{text:?}: {:?}",
            file.linear_layers()
        );
    }
}

/// `TemFile::from_file` names the file in every error, once, with the line where parsing
/// failed; the name a file gives itself (`%TemLibName:`) is its programs' name.
#[test]
fn files_are_read_by_path_and_named_by_their_lib_name() {
    let dir = cnn_testkit::Scratch::new("tem-test");
    let good = dir.join("good.tem");
    std::fs::write(
        &good,
        "%TemLibName:\tMyDilation\nNeighborhood: 1\nControl:\n1 1 1\n1 1 1\n1 1 1\nCurrent: 8\n",
    )
    .unwrap();
    let file = TemFile::from_file(&good).unwrap();
    assert_eq!(file.name(), Some("MyDilation"));
    assert_eq!(file.program().unwrap().name(), "MyDilation");
    let unnamed = TemFile::parse("%TemLibName:\t- ?\nNeighborhood: 1\n").unwrap();
    assert_eq!(unnamed.name(), None);

    let bad = dir.join("bad.tem");
    std::fs::write(&bad, "Neighborhood: 1\nFeedback:\n0 0 0\n0 x 0\n").unwrap();
    let text = TemFile::from_file(&bad).unwrap_err().to_string();
    let shown = bad.display().to_string();
    assert!(text.starts_with(&format!("{shown}: line ")), "{text}");
    assert_eq!(text.matches(&shown).count(), 1, "{text}");

    let missing = dir.join("missing.tem");
    let text = TemFile::from_file_lenient(&missing)
        .unwrap_err()
        .to_string();
    assert!(text.starts_with(&missing.display().to_string()), "{text}");
    assert_eq!(text.matches("missing.tem").count(), 1, "{text}");
}
