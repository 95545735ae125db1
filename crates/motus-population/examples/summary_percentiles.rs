//! The 5th, 50th and 95th percentiles of summary columns over the solved cases, as a
//! Markdown table: `cargo run -p motus-population --example summary_percentiles --
//! OUT/summary.csv peak_r_shoulder_flexion l5s1_peak ...`.

use motus_population::regression::percentile;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("give OUT/summary.csv and column names")?;
    let columns: Vec<String> = args.collect();
    let mut reader = csv::Reader::from_path(&path)?;
    let header: Vec<String> = reader.headers()?.iter().map(String::from).collect();
    let status = header
        .iter()
        .position(|h| h == "status")
        .ok_or("no status column")?;
    let rows: Vec<csv::StringRecord> = reader.records().collect::<Result<_, _>>()?;
    let solved: Vec<&csv::StringRecord> = rows.iter().filter(|r| &r[status] == "solved").collect();
    println!(
        "{} cases, {} solved ({:.1} %)\n",
        rows.len(),
        solved.len(),
        100.0 * solved.len() as f64 / rows.len() as f64
    );
    println!("| column | P5 | P50 | P95 |\n|---|---|---|---|");
    for c in &columns {
        let i = header
            .iter()
            .position(|h| h == c)
            .ok_or(format!("no column {c}"))?;
        let v: Vec<f64> = solved.iter().filter_map(|r| r[i].parse().ok()).collect();
        println!(
            "| {c} | {:.2} | {:.2} | {:.2} |",
            percentile(&v, 5.0),
            percentile(&v, 50.0),
            percentile(&v, 95.0)
        );
    }
    Ok(())
}
