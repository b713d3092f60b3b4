//! `aris`: the command line over the aris library.
//!
//! A thin layer: parse arguments (clap), load and validate the model file, call the library,
//! present the result as a table (default), JSON (`--json`), CSV or a plot. Exit codes: 0 on
//! success, 1 when an analysis fails (or an output cannot be written), 2 when the input (a
//! file, an argument or an output path) is at fault; a closed standard output (`| head`) ends
//! the run quietly with 0, and SIGINT/SIGTERM/SIGHUP with 128 + the signal after removing
//! temporary files.

mod commands;
mod design_cmd;
mod emit;
mod export;
mod export_ss;
mod fit_cmd;
mod limits;
mod load;
mod mat5;
mod out;
mod plot;
mod report;
mod study_cmd;
mod study_report;
mod uff_out;
mod write;

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Antiresonance vibration isolators (Braun 1980) from a TOML model. Commands: report, tune,
/// frf, modes, zeros, time, export, fit, study, sweep, design, params, serve.
#[derive(Debug, Parser)]
#[command(name = "aris", version, about, long_about = None)]
pub struct Cli {
    /// Print machine-readable JSON instead of tables.
    #[arg(long, global = true)]
    pub json: bool,
    /// Worker threads for the frequency sweeps (0 or absent: one per core).
    #[arg(long, global = true, value_parser = parse_threads)]
    pub threads: Option<usize>,
    #[command(subcommand)]
    pub command: Command,
}

/// What the binary parses: the analysis commands ([`Command`], run by `commands::run`) and
/// `serve`, which runs the web studio (`aris-serve`) instead.
#[derive(Debug, Parser)]
#[command(name = "aris", version, about, long_about = None)]
struct Top {
    /// Print machine-readable JSON instead of tables.
    #[arg(long, global = true)]
    json: bool,
    /// Worker threads for the frequency sweeps (0 or absent: one per core).
    #[arg(long, global = true, value_parser = parse_threads)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: TopCommand,
}

// Parsed once per run: the size difference of the variants costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Subcommand)]
enum TopCommand {
    #[command(flatten)]
    Run(Command),
    /// A local web studio for FILE: parameters as sliders, the transmissibility, tuning and
    /// a time history redrawn live; edits to FILE on disk reload the page. Prints the URL.
    Serve(ServeArgs),
}

/// `aris serve`.
#[derive(Debug, clap::Args)]
struct ServeArgs {
    /// The model file (TOML).
    file: PathBuf,
    /// Port (0: any free port; the URL printed says which).
    #[arg(long, default_value_t = 8080)]
    port: u16,
    /// Address to listen on; the default serves this machine only.
    #[arg(long, default_value = "127.0.0.1")]
    host: std::net::IpAddr,
    /// Open the page in the default browser (xdg-open).
    #[arg(long)]
    open: bool,
}

/// Runs `aris serve` until Ctrl-C: exit 2 if the file cannot be read, 1 if the server fails.
fn run_serve(a: &ServeArgs) -> ExitCode {
    if let Err(e) = aris_serve::AppState::open(&a.file) {
        let _ = writeln!(std::io::stderr(), "error: {e}");
        return ExitCode::from(2);
    }
    let open = a.open;
    let on_bound: aris_serve::OnBound = Box::new(move |addr| {
        let url = format!("http://{addr}/");
        let mut out = std::io::stdout();
        let _ = writeln!(
            out,
            "aris studio at {url} (port {}); Ctrl-C stops it",
            addr.port()
        );
        let _ = out.flush();
        if open {
            if let Err(e) = std::process::Command::new("xdg-open").arg(&url).spawn() {
                let _ = writeln!(
                    std::io::stderr(),
                    "note: --open: cannot start xdg-open: {e}"
                );
            }
        }
    });
    let opts = aris_serve::ServeOptions {
        on_bound: Some(on_bound),
    };
    let result = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| format!("cannot start the server's runtime: {e}"))
        .and_then(|rt| {
            rt.block_on(aris_serve::serve(
                &a.file,
                std::net::SocketAddr::new(a.host, a.port),
                opts,
            ))
        });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "error: {e}");
            ExitCode::from(1)
        }
    }
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Antiresonance (tuning) frequency of each isolator: by the full model and by the paper's
    /// exact and simplified equations; with --target-hz, the pendulum mass for a target.
    Tune {
        /// The model file (TOML).
        file: PathBuf,
        /// Target antiresonance frequency, Hz: prints the pendulum mass M_D that tunes to it.
        #[arg(long, allow_negative_numbers = true, conflicts_with = "targets")]
        target_hz: Option<f64>,
        /// Two targets F1 < F2, Hz: the pendulum mass and one stage (m, k) putting the two
        /// undamped antiresonances there (two-frequency isolation).
        #[arg(long, num_args = 2, value_names = ["F1", "F2"], allow_negative_numbers = true)]
        targets: Option<Vec<f64>>,
        /// With --targets: the stage mass ratio μ = m / M_D (default: half the largest that
        /// the targets allow).
        #[arg(long, requires = "targets", allow_negative_numbers = true)]
        stage_mass_ratio: Option<f64>,
        /// With --targets: which of the two solutions (upper: the stage's frequency nearer F2
        /// and the pendulum near its one-frequency mass; lower: nearer F1, light pendulum).
        #[arg(long, requires = "targets", value_enum, default_value_t = StageBranchArg::Upper)]
        stage_branch: StageBranchArg,
    },
    /// Natural frequencies, damping ratios and mode shapes.
    Modes {
        /// The model file (TOML).
        file: PathBuf,
        /// Write the damped modes as UFF 55 datasets to this file.
        #[arg(long)]
        uff: Option<PathBuf>,
    },
    /// Complex frequency response (amplitude and phase) of one or more channels.
    Frf {
        /// The model file (TOML).
        file: PathBuf,
        /// First frequency, Hz.
        #[arg(long, allow_negative_numbers = true)]
        from: f64,
        /// Last frequency, Hz (included).
        #[arg(long, allow_negative_numbers = true)]
        to: f64,
        /// Number of frequencies (at least 2; `2e4` is accepted; bounded by the memory the
        /// results need, at most 2 GiB).
        #[arg(long, value_parser = limits::parse_count)]
        points: usize,
        /// Space the frequencies logarithmically.
        #[arg(long)]
        log: bool,
        /// A channel (output) by name; repeat for several. Default: `transmissibility` for a
        /// rig file, every output of a generic file.
        #[arg(long = "channel")]
        channels: Vec<String>,
        /// The input (force) by name. Default: the model's first input.
        #[arg(long)]
        input: Option<String>,
        /// Write the data as CSV to this file.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Write a plot to this file (.svg or .png).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Write the channels as UFF 58 datasets (double precision ASCII) to this file.
        #[arg(long)]
        uff: Option<PathBuf>,
        /// The algorithm: auto (small system ≤ 8 coordinates, else component-modes when the
        /// model has that structure and it pays, else modal for long sweeps when accepted,
        /// else direct), direct (LU per frequency), small, modal (falls back to
        /// direct when refused), component-modes (coordinates with only their own mass,
        /// spring and damper eliminated exactly; `--json` says which ran and why).
        #[arg(long, value_enum, default_value_t = MethodArg::Auto)]
        method: MethodArg,
    },
    /// Fit the model's parameters to a measured FRF (UFF 58 or CSV) by Levenberg–Marquardt on
    /// log-magnitude and phase residuals: fitted values, standard errors, correlations.
    Fit {
        /// The model file (TOML).
        file: PathBuf,
        /// The measured FRF: .uff/.unv (dataset 58) or .csv (`freq_hz` and `re`,`im` or
        /// `mag`,`phase_deg`; optional `weight`).
        measured: PathBuf,
        /// A parameter path to fit (see `aris params`); repeat for several.
        #[arg(long = "param", required = true)]
        params: Vec<String>,
        /// The output (channel) the measurement is of. Default: `transmissibility` for a rig.
        #[arg(long)]
        channel: Option<String>,
        /// The input by name. Default: the model's first input.
        #[arg(long)]
        input: Option<String>,
        /// Fit only between LO and HI Hz.
        #[arg(long, num_args = 2, value_names = ["LO", "HI"], allow_negative_numbers = true)]
        band: Vec<f64>,
        /// The UFF 58 dataset to fit, 1-based among the file's 58 sets.
        #[arg(long)]
        dataset: Option<usize>,
        /// Pick the UFF 58 set by response DOF, NODE or NODE:DIRECTION.
        #[arg(long)]
        response: Option<String>,
        /// Pick the UFF 58 set by reference DOF, NODE or NODE:DIRECTION.
        #[arg(long)]
        reference: Option<String>,
        /// The most residual evaluations of the minimiser.
        #[arg(long, default_value_t = 200)]
        max_evaluations: usize,
        /// Write the measured-vs-model overlay (amplitude and phase) to this file (.svg, .png).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Write the fitted model (the input file with the fitted values) to this file.
        #[arg(long)]
        write: Option<PathBuf>,
    },
    /// Time history under sinusoidal or rotor-harmonic excitation; by default the isolation
    /// case (a sinusoid at the model's antiresonance), started on the steady state.
    Time {
        /// The model file (TOML).
        file: PathBuf,
        /// Excitation frequency, Hz (default: the model's antiresonance, the isolation case).
        #[arg(long, allow_negative_numbers = true, conflicts_with_all = ["rotor", "rotor_rpm"])]
        freq: Option<f64>,
        /// Use the file's `[rotor]` excitation (blade count, speed, harmonic amplitudes).
        #[arg(long)]
        rotor: bool,
        /// Rotor speed, rpm: excite at the blade-passage harmonics n·Ω, 2n·Ω, …
        #[arg(long, allow_negative_numbers = true)]
        rotor_rpm: Option<f64>,
        /// Blade count n (with --rotor-rpm; default: the file's `[rotor]`).
        #[arg(long)]
        blades: Option<u32>,
        /// Amplitude of each rotor harmonic, N, comma-separated (default: the file's
        /// `[rotor]`, or --amplitude for n·Ω alone).
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        harmonics: Vec<f64>,
        /// Amplitude of a single-frequency excitation, N.
        #[arg(long, default_value_t = 1000.0, allow_negative_numbers = true)]
        amplitude: f64,
        /// Duration, s (default: 5 periods of the lowest frequency; from rest, 5 time
        /// constants of the slowest mode, at most 60 s).
        #[arg(long, allow_negative_numbers = true)]
        duration: Option<f64>,
        /// Time step, s (default: 64 samples per period of the highest frequency). The scheme
        /// is exact for harmonic excitation: the step only sets the sampling.
        #[arg(long, allow_negative_numbers = true)]
        dt: Option<f64>,
        /// Start from rest (transient and build-up visible) instead of on the steady state.
        #[arg(long)]
        from_rest: bool,
        /// A channel by name; repeat for several. Default: all.
        #[arg(long = "channel")]
        channels: Vec<String>,
        /// Write the samples as CSV (`t_s`, then the channels).
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Write a plot (.svg or .png).
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// The paper's results for this model in one self-contained HTML page (plus a PNG and a
    /// CSV per figure and summary.json): parameters, tuning, modes, transmissibility,
    /// isolation-case time histories, rotor harmonics and isolation efficiency.
    Report {
        /// The model file (TOML).
        file: PathBuf,
        /// Output directory (default: `<file stem>-report` in the current directory).
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Transmission zeros (antiresonances) of input→output paths of any model.
    Zeros {
        /// The model file (TOML).
        file: PathBuf,
        /// A channel (output) by name; repeat for several. Default as for `frf`.
        #[arg(long = "channel")]
        channels: Vec<String>,
        /// The input (force) by name. Default: the model's first input.
        #[arg(long)]
        input: Option<String>,
    },
    /// Design parameters (every finite value of the file, by its path) and the metrics a
    /// study can compute for it.
    Params {
        /// The model file (TOML).
        file: PathBuf,
    },
    /// Sweep one parameter (or two, full grid) and compute metrics per design.
    Sweep(study_cmd::SweepArgs),
    /// Run the study a study file describes (see examples/studies/).
    Study {
        /// The model file (TOML).
        file: PathBuf,
        /// The study file (TOML).
        study: PathBuf,
        #[command(flatten)]
        out: study_cmd::OutArgs,
    },
    /// Design: choose the design file's free parameters within bounds so that its
    /// requirements hold and its objective is best (augmented Lagrangian around Nelder–Mead,
    /// multi-start); prints a before/after table, `--out` writes the designed model.
    Design {
        /// The model file (TOML).
        file: PathBuf,
        /// The design file (TOML): variables, requirements, objective.
        design: PathBuf,
        /// Write the designed model here (comments kept, changed values commented
        /// `# designed: was …`); only a converged, feasible design is written.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Seed of the further starts (overrides the design file's).
        #[arg(long)]
        seed: Option<u64>,
        /// Number of starts, the file's design first (overrides the design file's).
        #[arg(long)]
        starts: Option<usize>,
    },
    /// Export the model's linear system for other tools: the matrices M, C, K, B and output
    /// rows (JSON), or the state-space form A, B, C, D (JSON, numpy .npz, MATLAB .mat).
    Export {
        /// The model file (TOML).
        file: PathBuf,
        /// Write the reduced second-order matrices (and the original ones with their
        /// constraints) as JSON to this file.
        #[arg(long)]
        matrices: Option<PathBuf>,
        /// Write the first-order system A, B, C, D (physical states, input, output and state
        /// names) to this file: .json, .npz (numpy) or .mat (MATLAB/Octave), by the extension.
        #[arg(long = "state-space")]
        state_space: Option<PathBuf>,
        /// An input of the state-space system by name; repeat for several. Default: all.
        #[arg(long = "input")]
        inputs: Vec<String>,
        /// An output of the state-space system by name; repeat for several. Default: every
        /// output that has a state-space form.
        #[arg(long = "output")]
        outputs: Vec<String>,
    },
}

/// `--method` of `aris frf`.
/// `aris tune --stage-branch`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum StageBranchArg {
    /// The stage's frequency nearer F2.
    Upper,
    /// The stage's frequency nearer F1.
    Lower,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// Choose automatically.
    Auto,
    /// Equilibrated, pivoted LU per frequency.
    Direct,
    /// Fixed-size vectorised LDLᵀ (at most 8 reduced coordinates).
    Small,
    /// Sum over the poles of one eigendecomposition.
    Modal,
    /// Fuselage modal coordinates eliminated exactly, a small dense solve per frequency.
    ComponentModes,
}

impl From<MethodArg> for aris::frf::Method {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Auto => aris::frf::Method::Auto,
            MethodArg::Direct => aris::frf::Method::Direct,
            MethodArg::Small => aris::frf::Method::Small,
            MethodArg::Modal => aris::frf::Method::Modal,
            MethodArg::ComponentModes => aris::frf::Method::ComponentModes,
        }
    }
}

/// `--threads`: 0 (all cores) up to 1024.
fn parse_threads(s: &str) -> Result<usize, String> {
    let n: usize = s
        .parse()
        .map_err(|_| format!("`{s}` is not a thread count (a whole number, 0 = all cores)"))?;
    if n > 1024 {
        return Err(format!("{n} threads: at most 1024"));
    }
    Ok(n)
}

impl Command {
    /// The model file the command reads.
    pub fn file(&self) -> &Path {
        match self {
            Command::Tune { file, .. }
            | Command::Modes { file, .. }
            | Command::Frf { file, .. }
            | Command::Fit { file, .. }
            | Command::Time { file, .. }
            | Command::Report { file, .. }
            | Command::Zeros { file, .. }
            | Command::Params { file }
            | Command::Study { file, .. }
            | Command::Design { file, .. }
            | Command::Export { file, .. } => file,
            Command::Sweep(a) => &a.file,
        }
    }
}

/// How a failed run ends.
#[derive(Debug, PartialEq)]
enum Failure {
    /// Standard output was closed by its reader: exit 0 without a message.
    Quiet,
    /// The input is at fault: exit 2.
    Input,
    /// An analysis failed: exit 1, the message names the model file.
    Analysis,
    /// Writing an output or standard output failed: exit 1.
    Output,
}

fn classify(e: &anyhow::Error) -> Failure {
    if let Some(p) = e.downcast_ref::<commands::PartialOutput>() {
        return match classify(&p.error) {
            Failure::Quiet => Failure::Output,
            f => f,
        };
    }
    if let Some(s) = e.downcast_ref::<out::StdoutError>() {
        return if s.is_broken_pipe() {
            Failure::Quiet
        } else {
            Failure::Output
        };
    }
    if e.downcast_ref::<load::FileError>().is_some()
        || e.downcast_ref::<commands::UsageError>().is_some()
        || e.downcast_ref::<write::Refused>().is_some()
        || matches!(
            e.downcast_ref::<aris::Error>(),
            Some(aris::Error::InvalidArgument { .. } | aris::Error::UnknownName { .. })
        )
    {
        return Failure::Input;
    }
    if e.downcast_ref::<write::WriteError>().is_some() {
        return Failure::Output;
    }
    Failure::Analysis
}

fn main() -> ExitCode {
    let top = Top::parse();
    if let Some(n) = top.threads.filter(|&n| n > 0) {
        // Only fails if a pool was built already, which nothing here does first.
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
        {
            let _ = writeln!(std::io::stderr(), "error: --threads {n}: {e}");
            return ExitCode::from(2);
        }
    }
    let cli = match top.command {
        TopCommand::Serve(a) => return run_serve(&a),
        TopCommand::Run(command) => Cli {
            json: top.json,
            threads: top.threads,
            command,
        },
    };
    write::install_signal_cleanup();
    let Err(e) = commands::run(&cli).and_then(|()| out::flush()) else {
        return ExitCode::SUCCESS;
    };
    let failure = classify(&e);
    let message = match failure {
        Failure::Quiet => return ExitCode::SUCCESS,
        Failure::Analysis => format!("error: {}: {e:#}", cli.command.file().display()),
        Failure::Input | Failure::Output => format!("error: {e:#}"),
    };
    let _ = writeln!(std::io::stderr(), "{message}");
    if failure == Failure::Input {
        ExitCode::from(2)
    } else {
        ExitCode::from(1)
    }
}
