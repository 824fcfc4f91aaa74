//! `topo bench-data`: validate a bench folder and print what it holds.
use std::path::PathBuf;
use std::process::ExitCode;
use topo::bench_data::{BenchChannel, BenchData, FrictionRings, NoiseEstimate, NoiseSource};

/// Read and validate an engine-bench folder and print a summary: load points with speed (rpm), load (%)
/// and blow-by (l/min), the channels present with their crank step, and each channel's noise σ (from
/// bench.toml where given, and as estimated from the traces: white noise from 4th differences, MAD).
///
/// The folder holds any of blowby.csv (load_point, rpm, load_pct, blowby_l_min; l/min at 0 °C, 1.01325
/// bar), p2ndland.csv and pcyl.csv (load_point, crank_deg, p_bar; absolute bar), friction.csv
/// (load_point, crank_deg, friction_N; + toward the head), each also as .parquet, and optionally
/// bench.toml. Traces: firing TDC = 0°, one cycle on [-360°, 360°) at a uniform step. Writes nothing.
/// Exit code 2 with a message naming file, row and column when the data are not valid.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The bench folder.
    #[arg(long)]
    pub bench: PathBuf,
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let data = BenchData::read(&a.bench)?;
    let lps = data.load_points();
    println!("bench folder {}: {} load points", data.dir.display(), lps.len());
    if let Some(b) = &data.blowby {
        println!("  load point    rpm   load %   blow-by l/min");
        for p in &b.points {
            println!(
                "  {:>10} {:>6.0} {:>8.1} {:>15.3}",
                p.load_point,
                p.speed * 30.0 / std::f64::consts::PI,
                p.load * 100.0,
                p.blowby / BenchChannel::Blowby.to_si()
            );
        }
    } else {
        println!(
            "  load points {} (no blow-by file: speeds and loads unknown)",
            lps.iter().map(u32::to_string).collect::<Vec<_>>().join(", ")
        );
    }
    println!("channels:");
    for channel in BenchChannel::ALL {
        let Some(source) = data.source(channel) else {
            println!("  {:<18} absent", channel.description());
            continue;
        };
        let name = source
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let detail = match data.traces(channel) {
            None => format!("{} load points", lps.len()),
            Some(set) => {
                let mut steps: Vec<f64> = set.traces.iter().map(|t| t.trace.step.to_degrees()).collect();
                steps.sort_by(f64::total_cmp);
                steps.dedup_by(|x, y| (*x - *y).abs() < 1e-9);
                let steps: Vec<String> = steps.iter().map(|s| format!("{s:.4}")).collect();
                let samples: Vec<usize> = set.traces.iter().map(|t| t.trace.len()).collect();
                format!(
                    "{} load points x {} samples, step {} deg",
                    set.traces.len(),
                    samples.iter().max().copied().unwrap_or(0),
                    steps.join("/")
                )
            }
        };
        let rings = if channel == BenchChannel::Friction {
            match &data.config.friction_rings {
                FrictionRings::Pack => ", the whole pack".to_string(),
                FrictionRings::Rings(r) => {
                    format!(", rings: {}", r.iter().map(|r| r.name()).collect::<Vec<_>>().join(", "))
                }
            }
        } else {
            String::new()
        };
        println!("  {:<18} {name}: {detail}{rings}", channel.description());
    }
    let c = &data.config.crank;
    println!(
        "crank angles in the files: {} deg, firing TDC at {} deg; {}",
        c.range_text(),
        c.firing_tdc_deg,
        data.config_file.as_ref().map_or_else(
            || "no bench.toml (defaults)".to_string(),
            |p| format!("settings from {}", p.display())
        )
    );
    if !data.config.temperatures.is_empty() {
        println!("measured temperatures (degC): load point, groove top, groove 2nd, liner top, liner bottom");
        let show = |t: Option<f64>| t.map_or_else(|| "-".to_string(), |k| format!("{:.1}", k - 273.15));
        for t in &data.config.temperatures {
            println!(
                "  {:>10} {:>8} {:>8} {:>8} {:>8}",
                t.load_point,
                show(t.groove_top),
                show(t.groove_second),
                show(t.liner_top),
                show(t.liner_bottom)
            );
        }
    }
    println!("noise sigma          bench.toml    estimated (pooled; per load point min..max)    used");
    for n in data.noise() {
        print_noise(&n);
    }
    Ok(ExitCode::SUCCESS)
}

fn print_noise(n: &NoiseEstimate) {
    let (scale, unit) = match n.channel {
        BenchChannel::Blowby => (100.0, "%"),
        BenchChannel::Friction => (1.0, "N"),
        _ => (1e-5, "bar"),
    };
    let fmt = |v: f64| format!("{:.4} {unit}", v * scale);
    let given = n.given.map_or_else(|| "-".to_string(), fmt);
    let estimated = match n.estimated {
        None => "- (one value per load point)".to_string(),
        Some(e) => {
            let lo = n.per_load_point.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
            let hi = n.per_load_point.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
            format!("{}; {:.4}..{:.4}", fmt(e), lo * scale, hi * scale)
        }
    };
    let source = match n.source {
        NoiseSource::BenchToml => "bench.toml",
        NoiseSource::Estimated => "estimated",
        NoiseSource::Default => "default: no bench.toml value",
    };
    println!(
        "  {:<18} {:<13} {:<46} {} ({source})",
        n.channel.description(),
        given,
        estimated,
        fmt(n.sigma)
    );
    if let Some(d) = n.disagreement().filter(|&d| d > 0.3) {
        eprintln!(
            "warning: {}: the estimated noise differs from bench.toml's by {:.0} % (> 30 %): check the value or the \
             sensor (filtered noise, quantisation)",
            n.channel.description(),
            d * 100.0
        );
    }
}
