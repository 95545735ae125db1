mod common;

use common::*;
use motus_report::{comparison_csv, comparison_markdown, ComparisonRow};

fn rows() -> Vec<ComparisonRow> {
    let (result, _) = two_link_result(41);
    let mut hermite = ComparisonRow::from_result(&result, "T, q1, q2, qd1, qd2");
    hermite.discretization = "hermite".into();
    hermite.iterations = 316;
    hermite.final_time = 0.39312345;
    hermite.solve_seconds = 3.81;
    let mut failed = ComparisonRow::from_result(&result, "T, P|q1, P|q2");
    failed.formulation = "state_elimination".into();
    failed.status = "maximum_iterations_exceeded".into();
    failed.objective = f64::NAN;
    vec![
        ComparisonRow::from_result(&result, "T, q1, q2"),
        hermite,
        failed,
    ]
}

#[test]
fn markdown_table_has_a_header_and_one_line_per_row() {
    let rows = rows();
    let md = comparison_markdown(&rows);
    let lines: Vec<&str> = md.lines().collect();
    assert_eq!(lines.len(), 2 + rows.len());
    assert_eq!(
        lines[0],
        "| Formulation | Discretization | Variables | No. of variables | No. of constraints | \
         Jacobian non-zeros (sparse) | Jacobian non-zeros (dense) | Iterations | T (s) | Objective | CPU (s) | Status |"
    );
    assert!(lines[1].starts_with("| --- | --- | --- | ---: |"));
    for line in &lines {
        // 12 columns: 13 unescaped bars.
        assert_eq!(line.replace("\\|", "").matches('|').count(), 13, "{line}");
    }
    assert_eq!(
        lines[2],
        "| differential_inclusion | central_difference | T, q1, q2 | 89 | 88 | 596 | 7832 | 15 | 0.4000 | 0.400000 | 0.012 | solved |"
    );
    assert!(
        lines[3].contains("| hermite | T, q1, q2, qd1, qd2 |")
            && lines[3].contains("| 316 | 0.3931 |")
    );
    assert!(lines[4].contains("T, P\\|q1, P\\|q2") && lines[4].contains("| NaN |"));
    assert!(comparison_markdown(&[]).lines().count() == 2);
}

#[test]
fn csv_table_has_a_header_and_full_precision() {
    let rows = rows();
    let csv = comparison_csv(&rows);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + rows.len());
    assert!(lines[0].starts_with("Formulation,Discretization,Variables,No. of variables,"));
    assert!(lines[1].starts_with("differential_inclusion,central_difference,\"T, q1, q2\",89,88,596,7832,15,0.4,0.4,0.0123,solved"));
    assert!(lines[2].contains(",0.39312345,"));
    assert!(lines[3].ends_with(",maximum_iterations_exceeded"));
}
