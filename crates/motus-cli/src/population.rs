//! The population commands: `subject`, `ergonomics`, `batch` (and `batch merge`).

use crate::args::{BatchArgs, BatchCommand, SubjectArgs};
use crate::output::{errln, outln};
use crate::Failure;
use anyhow::{anyhow, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use motus_ocp::task::{load_task, MethodOverrides};
use motus_population::ansur::{ansur2_dir, find_subject, Sex};
use motus_population::batch::{self, load_sweep, run_sweep, Shard};
use motus_population::{subject_model, Person};
use motus_report::ergonomics::{ergonomics, ergonomics_table};
use motus_report::result::read_result_dir;
use motus_report::{check_writable_dir, write_atomically};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

pub fn subject_command(a: &SubjectArgs) -> Result<()> {
    let sex = match &a.sex {
        Some(s) => Some(Sex::parse(s).ok_or_else(|| anyhow!("--sex {s}: give male or female"))?),
        None => None,
    };
    let person = if let Some(id) = a.ansur_id {
        if a.stature.is_some()
            || a.mass.is_some()
            || a.stature_percentile.is_some()
            || a.mass_percentile.is_some()
        {
            return Err(anyhow!("--ansur-id takes the subject's own stature and mass: leave out --stature, --mass and the percentiles"));
        }
        let dir = ansur2_dir(a.ansur2.as_deref())?;
        Person::measured(&find_subject(&dir, id, sex).map_err(|e| anyhow!("--ansur-id {id}: {e}"))?)
    } else {
        let sex = sex.ok_or_else(|| anyhow!("give --sex (male or female), or --ansur-id"))?;
        match (a.stature, a.mass, a.stature_percentile, a.mass_percentile) {
            (Some(h), Some(m), None, None) => Person::new(sex, h, m),
            (None, None, Some(ph), Some(pm)) => Person::at_percentiles(sex, ph, pm).map_err(|e| anyhow!("{e}"))?,
            _ => {
                return Err(anyhow!(
                    "give --stature and --mass, or --stature-percentile and --mass-percentile (or --ansur-id)"
                ))
            }
        }
    };
    let s = subject_model(&person, a.body).map_err(|e| anyhow!("{e}"))?;
    if let Some(dir) = a.output.parent().filter(|d| !d.as_os_str().is_empty()) {
        check_writable_dir(dir)?;
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    write_atomically(&a.output, s.to_toml().as_bytes())?;
    outln!(
        "{}: {} model, stature {:.4} m, body mass {:.2} kg, model mass {:.3} kg",
        person.label,
        a.body.builtin(person.sex),
        person.stature,
        person.mass,
        s.model.links.iter().map(|l| l.mass).sum::<f64>()
    )?;
    outln!(
        "{:<18} {:>10} {:>12} {:>8}",
        "measure",
        "length m",
        "residual SD",
        "factor"
    )?;
    for m in &s.measures {
        outln!(
            "{:<18} {:>10.4} {:>12.4} {:>8.4}",
            m.measure,
            m.modelled,
            m.residual_sd,
            m.factor
        )?;
    }
    errln!("wrote {}", a.output.display());
    Ok(())
}

pub fn ergonomics_command(
    result_dir: &Path,
    task: Option<&Path>,
    json: Option<&Path>,
) -> Result<()> {
    let result = read_result_dir(result_dir)?;
    let file = result_dir.join("result.json");
    let model = result.build_model(&file)?;
    let task_path = task
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from(&result.task));
    let loaded = load_task(&task_path, &MethodOverrides::default());
    let (loads, lifting) = match (&loaded, task) {
        (Ok(t), _) => (t.problem.loads.clone(), t.spec.lifting.clone()),
        (Err(e), Some(_)) => return Err(anyhow!("--task: {e}")),
        (Err(e), None) => {
            errln!(
                "note: cannot read the result's task ({e}); the L5/S1 moment leaves out its loads and there is no NIOSH rating (give --task FILE)"
            );
            (Vec::new(), None)
        }
    };
    let e = ergonomics(&result, &model, &loads, lifting.as_ref(), &file)?;
    outln!("{}", ergonomics_table(&e).trim_end())?;
    let out = json
        .map(Path::to_path_buf)
        .unwrap_or_else(|| result_dir.join("ergonomics.json"));
    let text = serde_json::to_string_pretty(&e)? + "\n";
    write_atomically(&out, text.as_bytes())?;
    errln!("wrote {}", out.display());
    Ok(())
}

pub fn batch_command(a: &BatchArgs) -> Result<(), Failure> {
    if let Some(BatchCommand::Merge {
        sweep,
        dirs,
        output,
        ansur2,
    }) = &a.command
    {
        let sw = load_sweep(sweep, ansur2.as_deref()).map_err(|e| anyhow!("{e}"))?;
        check_writable_dir(output)?;
        let dirs: Vec<PathBuf> = if dirs.is_empty() {
            vec![output.clone()]
        } else {
            dirs.clone()
        };
        let records = batch::merge(&sw, &dirs, output).map_err(|e| anyhow!("{e}"))?;
        let files = batch::write_outputs(&sw, output, Shard::WHOLE).map_err(|e| anyhow!("{e}"))?;
        errln!("merged {} cases", records.len());
        for f in files {
            outln!("{}", f.display())?;
        }
        return Ok(());
    }
    let sweep_path = a
        .sweep
        .as_ref()
        .ok_or_else(|| anyhow!("give the sweep file: motus batch SWEEP.toml"))?;
    let sweep = load_sweep(sweep_path, a.ansur2.as_deref()).map_err(|e| anyhow!("{e}"))?;
    let from_env = Shard::from_env(&|k| std::env::var(k).ok()).map_err(|e| anyhow!("{e}"))?;
    let shard = match (&a.shard, from_env) {
        (Some(s), _) => Shard::parse(s).map_err(|e| anyhow!("--shard {e}"))?,
        (None, Some(s)) => s,
        (None, None) => Shard::WHOLE,
    };
    check_writable_dir(&a.output)?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        let _ = ctrlc::set_handler(move || {
            if stop.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
    }
    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(0)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} cases, {elapsed} elapsed, ETA {eta} {msg}",
        )
        .expect("a valid template"),
    );
    if !shard.is_whole() {
        errln!("shard {}/{}", shard.index, shard.count);
    }
    let report = run_sweep(
        &sweep,
        &a.output,
        shard,
        a.threads,
        Arc::clone(&stop),
        &|p| {
            bar.set_length(p.total as u64);
            bar.set_position(p.done as u64);
            if p.skipped > 0 {
                bar.set_message(format!("({} from an earlier run)", p.skipped));
            }
        },
    )
    .map_err(|e| anyhow!("{e}"))?;
    bar.finish_and_clear();
    let files = batch::write_outputs(&sweep, &a.output, shard).map_err(|e| anyhow!("{e}"))?;
    errln!(
        "{} of {} cases done ({} from an earlier run)",
        report.done,
        report.total,
        report.skipped
    );
    for f in files {
        outln!("{}", f.display())?;
    }
    if report.stopped {
        errln!(
            "stopped: run the same command again to finish the remaining {} cases",
            report.total - report.done
        );
        return Err(Failure::Solve);
    }
    Ok(())
}
