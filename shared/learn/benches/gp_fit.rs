//! Seconds per fitrgp-faithful fit at the paper's size (n = 5222 training rows, d = 5 inputs:
//! subset-of-data hyperparameters on 2000 rows + exact prediction factor on all 5222) and
//! bootstrap reps per core-hour (one rep = one fit on a resampled training set, warm-started,
//! + predictive means of 1800 resampled test rows), single-threaded.
//!
//! The data are synthetic, shaped like the virtual database's PTT_LCA-Fem rows: path length
//! L ~ N(0.89, 0.09) m, aPWV ~ N(8, 1.5) m/s (the target), HR ~ U(55, 95) bpm, and four timings in
//! ms — foot L/aPWV plus 2 ms jitter, peak, steepest rise and notch offset from it by HR-dependent
//! amounts. The same rows go to `data.csv` under the bench's temporary folder for
//! `tools/oracle/sklearn_bench.py`.
//!
//! First an exact fit on the first 2000 training rows, the like-for-like comparison with
//! `tools/oracle/sklearn_bench.py --rows 2000`.
//!
//! `cargo bench -p learn --bench gp_fit` (LEARN_BENCH_FITS, default 3, sets the repetitions).

use learn::bootstrap::resample_indices;
use learn::{fit, pearson, FitOptions, Inputs};
use std::io::Write;
use std::time::Instant;

const TRAINING_ROWS: usize = 5222;
const TEST_ROWS: usize = 1800;

/// CPU seconds of this process (user + system, /proc/self/stat fields 14 and 15, in the kernel's
/// USER_HZ = 100 ticks). On a shared, oversubscribed machine wall time measures the neighbours;
/// CPU time is what a core-hour buys. Every fit here is single-threaded.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").expect("/proc/self/stat");
    let after_name = &stat[stat.rfind(')').expect("stat format") + 2..];
    let fields: Vec<&str> = after_name.split_whitespace().collect();
    let ticks: u64 = fields[11].parse::<u64>().unwrap() + fields[12].parse::<u64>().unwrap();
    ticks as f64 / 100.0
}

/// Wall and CPU seconds of `work`.
fn timed<T>(work: impl FnOnce() -> T) -> (T, f64, f64) {
    let (wall, cpu) = (Instant::now(), cpu_seconds());
    let result = work();
    (result, wall.elapsed().as_secs_f64(), cpu_seconds() - cpu)
}

struct Generator(u64);

impl Generator {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// One subject: inputs (ff, p, D, DAT in ms; HR in bpm) and aPWV in m/s.
fn subject(g: &mut Generator) -> ([f64; 5], f64) {
    let apwv = (8.0 + 1.5 * g.normal()).clamp(4.0, 14.0);
    let path_m = 0.89 + 0.09 * g.normal();
    let hr = 55.0 + 40.0 * g.uniform();
    let foot = 1000.0 * path_m / apwv + 2.0 * g.normal();
    let peak = foot + 60.0 - 0.3 * hr + 4.0 * g.normal();
    let steepest = foot + 15.0 + 0.02 * apwv * apwv + 2.0 * g.normal();
    let notch = foot + 320.0 - 1.6 * hr + 8.0 * g.normal();
    ([foot, peak, steepest, notch, hr], apwv)
}

fn dataset(rows: usize, g: &mut Generator) -> (Inputs, Vec<f64>) {
    let (mut values, mut targets) = (Vec::with_capacity(rows * 5), Vec::with_capacity(rows));
    for _ in 0..rows {
        let (inputs, target) = subject(g);
        values.extend(inputs);
        targets.push(target);
    }
    (Inputs::new(rows, 5, values).expect("finite synthetic inputs"), targets)
}

fn write_csv(path: &std::path::Path, sets: [(&str, &Inputs, &[f64]); 2]) -> std::io::Result<()> {
    let mut file = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(file, "split,ff_ms,p_ms,d_ms,dat_ms,hr_bpm,apwv_m_s")?;
    for (split, x, y) in sets {
        for (i, target) in y.iter().enumerate() {
            let row: Vec<String> = x.row(i).iter().map(|v| format!("{v:?}")).collect();
            writeln!(file, "{split},{},{target:?}", row.join(","))?;
        }
    }
    Ok(())
}

fn main() {
    let repetitions: usize = std::env::var("LEARN_BENCH_FITS").ok().and_then(|v| v.parse().ok()).unwrap_or(3);
    let mut g = Generator(20190611);
    let (train_x, train_y) = dataset(TRAINING_ROWS, &mut g);
    let (test_x, test_y) = dataset(TEST_ROWS, &mut g);
    let csv = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("learn-bench-data.csv");
    write_csv(&csv, [("train", &train_x, &train_y), ("test", &test_x, &test_y)]).expect("bench data written");
    println!("data: {} ({TRAINING_ROWS} train, {TEST_ROWS} test, d = 5)", csv.display());

    // Like for like with scikit-learn's exact fit on the first 2000 rows (sklearn_bench.py --rows).
    let exact_rows: Vec<usize> = (0..2000).collect();
    let exact_y: Vec<f64> = exact_rows.iter().map(|&i| train_y[i]).collect();
    let (exact, wall, cpu) =
        timed(|| fit(&train_x.select_rows(&exact_rows), &exact_y, &FitOptions::default()).expect("exact fit"));
    let r = pearson(&exact.predict_mean(&test_x).expect("predict"), &test_y).expect("r");
    let evaluations = exact.summary().evaluations;
    println!(
        "exact fit on the first 2000 rows: {wall:.2} s wall, {cpu:.2} s CPU, {evaluations} evaluations \
         ({:.3} CPU s each), test r = {r:.4}",
        cpu / evaluations as f64
    );

    let mut point_estimate = None;
    for repetition in 0..repetitions {
        let options = FitOptions { seed: repetition as u64, ..FitOptions::default() };
        let (model, wall, cpu) = timed(|| fit(&train_x, &train_y, &options).expect("fit"));
        let r = pearson(&model.predict_mean(&test_x).expect("predict"), &test_y).expect("r");
        let s = model.summary();
        println!(
            "cold fit {repetition}: {wall:.2} s wall, {cpu:.2} s CPU ({} iterations, {} evaluations, converged {}), \
             test r = {r:.4}",
            s.iterations, s.evaluations, s.converged
        );
        point_estimate.get_or_insert(model);
    }
    let point_estimate = point_estimate.expect("at least one fit");
    let mut rep_seconds = Vec::new();
    for rep in 0..repetitions as u64 {
        let (wall, cpu) = (Instant::now(), cpu_seconds());
        let train = resample_indices(TRAINING_ROWS, 1, rep);
        let test = resample_indices(TEST_ROWS, 2, rep);
        let y: Vec<f64> = train.iter().map(|&i| train_y[i]).collect();
        let options = FitOptions {
            seed: rep,
            warm_start: Some(point_estimate.hyperparameters().clone()),
            ..FitOptions::default()
        };
        let model = fit(&train_x.select_rows(&train), &y, &options).expect("bootstrap fit");
        let predicted = model.predict_mean(&test_x.select_rows(&test)).expect("predict");
        let truth: Vec<f64> = test.iter().map(|&i| test_y[i]).collect();
        let r = pearson(&predicted, &truth).expect("r");
        let (wall, cpu) = (wall.elapsed().as_secs_f64(), cpu_seconds() - cpu);
        let evaluations = model.summary().evaluations;
        println!("bootstrap rep {rep}: {wall:.2} s wall, {cpu:.2} s CPU ({evaluations} evaluations), r = {r:.4}");
        rep_seconds.push(cpu);
    }
    let mean = rep_seconds.iter().sum::<f64>() / rep_seconds.len() as f64;
    println!("bootstrap: {mean:.2} CPU s per rep, {:.0} reps per core-hour", 3600.0 / mean);
}
