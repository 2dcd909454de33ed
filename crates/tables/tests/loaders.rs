//! Loaders: a good CSV and TOML file, one malformed file per loader error,
//! and a fuzz of both parsers with random bytes (no panic on any input).
#![allow(clippy::needless_range_loop)]

use hsv_tables::{ParseFault, Scheme, TableError, TableOptions, TableSet};
use proptest::prelude::*;

const GOOD_CSV: &str = "\
# provenance: test
# axes: mach, alpha_deg
mach,alpha_deg,cl,cd
2,0,0.0,0.02
1,0,0.0,0.01
1,4,0.2,0.03
2,4,0.1,0.04
3,0,0.0,0.05
3,4,0.05,0.06
";

fn csv_fault(text: &str) -> (Option<usize>, Option<usize>, ParseFault) {
    match TableSet::from_csv_str(text, "bad.csv") {
        Err(TableError::Parse {
            source_name,
            line,
            column,
            fault,
        }) => {
            assert_eq!(source_name, "bad.csv");
            (line, column, fault)
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
}

fn toml_fault(text: &str) -> (Option<usize>, Option<usize>, ParseFault) {
    match TableSet::from_toml_str(text, "bad.toml") {
        Err(TableError::Parse {
            source_name,
            line,
            column,
            fault,
        }) => {
            assert_eq!(source_name, "bad.toml");
            (line, column, fault)
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
}

#[test]
fn good_csv_loads_in_any_row_order() {
    let s = TableSet::from_csv_str(GOOD_CSV, "good.csv").unwrap();
    assert_eq!(s.axis_names(), vec!["mach", "alpha_deg"]);
    assert_eq!(s.vars(), vec!["cl", "cd"]);
    assert_eq!(s.axes()[0].points(), &[1.0, 2.0, 3.0]);
    assert_eq!(
        s.values("cd").unwrap(),
        &[0.01, 0.03, 0.02, 0.04, 0.05, 0.06]
    );
    assert_eq!(s.comments()[0], "provenance: test");
    let t = s.table("cl", TableOptions::scheme(Scheme::Linear)).unwrap();
    assert_eq!(t.eval(&[1.0, 4.0]).unwrap().value, 0.2);
    let e = s.table("nope", TableOptions::default()).unwrap_err();
    assert!(e.to_string().contains("cl, cd"), "{e}");
}

#[test]
fn csv_with_bom_and_crlf_line_ends_loads() {
    let text = format!("\u{feff}{}", GOOD_CSV.replace('\n', "\r\n"));
    let s = TableSet::from_csv_str(&text, "crlf.csv").unwrap();
    let c = TableSet::from_csv_str(GOOD_CSV, "good.csv").unwrap();
    assert_eq!(s.axes(), c.axes());
    assert_eq!(s.values("cd"), c.values("cd"));
}

#[test]
fn good_toml_loads_and_matches_csv() {
    let text = r#"
# provenance: test
[[axis]]
name = "mach"
values = [1, 2, 3]
[[axis]]
name = "alpha_deg"
values = [0.0, 4.0]
[vars]
cl = [0.0, 0.2, 0.0, 0.1, 0.0, 0.05]
cd = [0.01, 0.03, 0.02, 0.04, 0.05, 0.06]
"#;
    let s = TableSet::from_toml_str(text, "good.toml").unwrap();
    let c = TableSet::from_csv_str(GOOD_CSV, "good.csv").unwrap();
    assert_eq!(s.axes(), c.axes());
    assert_eq!(s.values("cl"), c.values("cl"));
    assert_eq!(s.values("cd"), c.values("cd"));
}

#[test]
fn csv_missing_axes_line() {
    let (_, _, f) = csv_fault("mach,cl\n1,2\n2,3\n");
    assert_eq!(f, ParseFault::MissingAxesLine);
}

#[test]
fn csv_duplicate_axes_line() {
    let (l, _, f) = csv_fault("# axes: a\n# axes: a\na,v\n1,2\n2,3\n");
    assert_eq!(
        (l, f),
        (Some(2), ParseFault::DuplicateAxesLine { first_line: 1 })
    );
}

#[test]
fn csv_too_many_axes() {
    let (l, _, f) = csv_fault("# axes: a,b,c,d,e,f,g\na,b,c,d,e,f,g,v\n");
    assert_eq!(
        (l, f),
        (Some(1), ParseFault::AxisCount { count: 7, max: 6 })
    );
}

#[test]
fn csv_empty_axis_name() {
    let (_, _, f) = csv_fault("# axes: a,,b\na,b,v\n");
    assert_eq!(f, ParseFault::EmptyAxisName);
}

#[test]
fn csv_missing_header() {
    let (_, _, f) = csv_fault("# axes: a\n# nothing else\n");
    assert_eq!(f, ParseFault::MissingHeader);
}

#[test]
fn csv_duplicate_and_empty_column() {
    let (l, c, f) = csv_fault("# axes: a\na,v,v\n");
    assert_eq!(
        (l, c, f),
        (
            Some(2),
            Some(3),
            ParseFault::DuplicateColumn { name: "v".into() }
        )
    );
    let (l, c, f) = csv_fault("# axes: a\na,,v\n");
    assert_eq!((l, c, f), (Some(2), Some(2), ParseFault::EmptyColumnName));
}

#[test]
fn csv_axis_not_in_header() {
    let (l, _, f) = csv_fault("# axes: mach\nalpha,cl\n1,2\n");
    assert_eq!(
        (l, f),
        (
            Some(2),
            ParseFault::AxisNotInHeader {
                axis: "mach".into()
            }
        )
    );
}

#[test]
fn csv_no_variables() {
    let (_, _, f) = csv_fault("# axes: a, b\na,b\n1,2\n");
    assert_eq!(f, ParseFault::NoVariables);
}

#[test]
fn csv_wrong_field_count() {
    let (l, _, f) = csv_fault("# axes: a\na,v\n1,2\n2,3,4\n");
    assert_eq!(
        (l, f),
        (
            Some(4),
            ParseFault::FieldCount {
                expected: 2,
                got: 3
            }
        )
    );
}

#[test]
fn csv_not_a_number() {
    let (l, c, f) = csv_fault("# axes: a\na,v\n1,2\n2,abc\n");
    assert_eq!((l, c), (Some(4), Some(2)));
    assert_eq!(
        f,
        ParseFault::NotANumber {
            column: "v".into(),
            text: "abc".into()
        }
    );
}

#[test]
fn csv_nan_value() {
    let (l, c, f) = csv_fault("# axes: a\na,v\n1,NaN\n2,3\n");
    assert_eq!((l, c), (Some(3), Some(2)));
    assert!(
        matches!(f, ParseFault::NonFinite { ref column, value } if column == "v" && value.is_nan())
    );
}

#[test]
fn csv_infinite_value() {
    let (l, c, f) = csv_fault("# axes: a\na,v\n1,2\ninf,3\n");
    assert_eq!((l, c), (Some(4), Some(1)));
    assert_eq!(
        f,
        ParseFault::NonFinite {
            column: "a".into(),
            value: f64::INFINITY
        }
    );
}

#[test]
fn csv_too_few_points_on_an_axis() {
    let (_, c, f) = csv_fault("# axes: a, b\na,b,v\n1,5,0\n2,5,0\n");
    assert_eq!(c, Some(2));
    assert_eq!(
        f,
        ParseFault::TooFewPoints {
            axis: "b".into(),
            count: 1
        }
    );
}

#[test]
fn csv_duplicate_grid_point() {
    let (l, _, f) = csv_fault("# axes: a\na,v\n1,2\n2,3\n1,4\n");
    assert_eq!(l, Some(5));
    assert_eq!(
        f,
        ParseFault::DuplicatePoint {
            point: "a=1".into(),
            first_line: 3
        }
    );
}

#[test]
fn csv_missing_grid_point() {
    let (l, _, f) = csv_fault("# axes: a, b\na,b,v\n1,0,0\n1,1,0\n2,0,0\n");
    assert_eq!(l, None);
    assert_eq!(
        f,
        ParseFault::MissingPoint {
            point: "a=2, b=1".into(),
            shape: "2 x 2".into()
        }
    );
}

#[test]
fn csv_error_message_is_one_line_with_file_line_column() {
    let e = TableSet::from_csv_str("# axes: a\na,v\n1,2\n2,abc\n", "x/cl.csv").unwrap_err();
    let m = e.to_string();
    assert_eq!(m, "x/cl.csv:4:2: column `v`: `abc` is not a number");
}

const AX: &str = "[[axis]]\nname = \"a\"\nvalues = [0.0, 1.0]\n";

#[test]
fn toml_syntax_error_has_line_and_column() {
    let (l, c, f) = toml_fault("[[axis]]\nname = \"a\"\nvalues = [0.0, 1.0\n");
    assert!(l.is_some() && c.is_some());
    assert!(matches!(f, ParseFault::Toml { .. }));
}

#[test]
fn toml_non_increasing_axis() {
    let (l, _, f) =
        toml_fault("[[axis]]\nname = \"a\"\nvalues = [0.0, 2.0, 1.0]\n[vars]\nv = [1, 2, 3]\n");
    assert_eq!(l, Some(3));
    assert_eq!(
        f,
        ParseFault::NonIncreasing {
            axis: "a".into(),
            index: 2,
            prev: 2.0,
            value: 1.0
        }
    );
}

#[test]
fn toml_duplicate_axis_value() {
    let (_, c, f) =
        toml_fault("[[axis]]\nname = \"a\"\nvalues = [0.0, 1.0, 1.0]\n[vars]\nv = [1, 2, 3]\n");
    assert_eq!(c, Some(21));
    assert_eq!(
        f,
        ParseFault::NonIncreasing {
            axis: "a".into(),
            index: 2,
            prev: 1.0,
            value: 1.0
        }
    );
}

#[test]
fn toml_too_few_points() {
    let (_, _, f) = toml_fault("[[axis]]\nname = \"a\"\nvalues = [0.0]\n[vars]\nv = [1]\n");
    assert_eq!(
        f,
        ParseFault::TooFewPoints {
            axis: "a".into(),
            count: 1
        }
    );
}

#[test]
fn toml_nan_and_inf() {
    let (l, _, f) = toml_fault(&format!("{AX}[vars]\nv = [1.0, nan]\n"));
    assert_eq!(l, Some(5));
    assert!(matches!(f, ParseFault::NonFinite { value, .. } if value.is_nan()));
    let (_, _, f) = toml_fault("[[axis]]\nname = \"a\"\nvalues = [0.0, inf]\n[vars]\nv = [1, 2]\n");
    assert!(matches!(f, ParseFault::NonFinite { value, .. } if value == f64::INFINITY));
}

#[test]
fn toml_wrong_value_count() {
    let (l, _, f) = toml_fault(&format!("{AX}[vars]\nv = [1.0, 2.0, 3.0]\n"));
    assert_eq!(l, Some(5));
    assert_eq!(
        f,
        ParseFault::ValueCount {
            var: "v".into(),
            expected: 2,
            got: 3,
            shape: "2".into()
        }
    );
}

#[test]
fn toml_not_a_number() {
    let (_, _, f) = toml_fault(&format!("{AX}[vars]\nv = [1.0, \"x\"]\n"));
    assert!(matches!(f, ParseFault::NotANumber { .. }));
}

#[test]
fn toml_duplicate_axis_name_and_no_vars() {
    let (_, _, f) = toml_fault(&format!("{AX}{AX}[vars]\nv = [1, 2, 3, 4]\n"));
    assert_eq!(f, ParseFault::DuplicateColumn { name: "a".into() });
    let (_, _, f) = toml_fault(&format!("{AX}[vars]\n"));
    assert_eq!(f, ParseFault::NoVariables);
}

#[test]
fn load_by_extension_and_io_errors() {
    let dir = std::env::temp_dir().join(format!("hsv-tables-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("t.csv");
    std::fs::write(&p, GOOD_CSV).unwrap();
    assert_eq!(TableSet::load(&p).unwrap().vars(), vec!["cl", "cd"]);
    let q = dir.join("t.dat");
    std::fs::write(&q, GOOD_CSV).unwrap();
    assert!(matches!(
        TableSet::load(&q),
        Err(TableError::Parse {
            fault: ParseFault::UnknownFormat,
            ..
        })
    ));
    assert!(matches!(
        TableSet::load(&dir.join("missing.csv")),
        Err(TableError::Io { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn example_table_loads() {
    let text = include_str!("../../../data/examples/winged_cone_aero_basic.csv");
    let s = TableSet::from_csv_str(text, "winged_cone_aero_basic.csv").unwrap();
    assert_eq!(s.axes()[0].len(), 11);
    assert_eq!(s.axes()[1].len(), 9);
    assert!(!s.axes()[0].is_uniform());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn parsers_never_panic_on_random_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = TableSet::from_csv_str(&text, "fuzz.csv");
        let _ = TableSet::from_toml_str(&text, "fuzz.toml");
    }

    #[test]
    fn csv_parser_never_panics_on_csv_like_text(
        text in "(# axes: [ab, ]{0,6}\n)?([ab,v0-9.\\-e]{0,12}\n){0,12}"
    ) {
        if let Ok(s) = TableSet::from_csv_str(&text, "fuzz.csv") {
            for v in s.vars() {
                let t = s.table(v, TableOptions::default()).unwrap();
                let x: Vec<f64> = t.axes().iter().map(|a| a.lo()).collect();
                prop_assert!(t.eval(&x).is_ok());
            }
        }
    }

    #[test]
    fn toml_parser_never_panics_on_toml_like_text(
        text in "(\\[\\[axis\\]\\]\nname = \"[ab]\"\nvalues = \\[[0-9., ]{0,10}\\]\n){0,3}(\\[vars\\]\n)?(v = \\[[0-9., naif]{0,12}\\]\n)?"
    ) {
        let _ = TableSet::from_toml_str(&text, "fuzz.toml");
    }
}
