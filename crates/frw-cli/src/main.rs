//! `frw`: ride dynamics of a tracked vehicle with flexible road wheels, from the command line.

mod commands;
mod design;
mod diagnose;
mod plot;
mod progress;
mod report;
mod sweep;
mod tables;
mod twin;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use frw_ops::analysis::RoadRequest;

#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Ride-dynamics simulator for tracked vehicles with flexible road wheels (7-DOF half vehicle).
#[derive(Debug, Parser)]
#[command(name = "frw", version, about, long_about = None)]
pub struct Cli {
    /// Print exactly one JSON object on stdout instead of tables.
    #[arg(long, global = true)]
    json: bool,
    #[command(subcommand)]
    command: Command,
}

/// Road synthesis method.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum MethodArg {
    /// Filtered white noise (exact Ornstein–Uhlenbeck transition).
    Fwn,
    /// Harmonic superposition.
    Harmonic,
}

impl MethodArg {
    /// The library's default synthesis method, as an option value.
    fn library_default() -> Self {
        match RoadRequest::default().method {
            frw_core::road::Method::Fwn => MethodArg::Fwn,
            frw_core::road::Method::Harmonic => MethodArg::Harmonic,
        }
    }
}

/// Encoding of an MCAP log's messages.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub(crate) enum LogEncoding {
    /// Protobuf: frw's records in single precision and Foxglove's own descriptors, a
    /// quarter of JSON's compression work.
    Protobuf,
    /// JSON with JSON Schemas (Foxglove's published ones for the 3-D view): readable
    /// with a text tool.
    Json,
}

impl LogEncoding {
    /// The library's default encoding, as an option value.
    pub(crate) fn library_default() -> Self {
        match frw_io::mcap_log::Encoding::default() {
            frw_io::mcap_log::Encoding::Protobuf => LogEncoding::Protobuf,
            frw_io::mcap_log::Encoding::Json => LogEncoding::Json,
        }
    }

    pub(crate) fn encoding(self) -> frw_io::mcap_log::Encoding {
        match self {
            LogEncoding::Protobuf => frw_io::mcap_log::Encoding::Protobuf,
            LogEncoding::Json => frw_io::mcap_log::Encoding::Json,
        }
    }
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Simulate a scenario: writes an MCAP log and prints Tables 5–7 and ISO 2631-1 comfort.
    Run {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// MCAP log to write [default: out/<scenario name>.mcap].
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Do not write an MCAP log.
        #[arg(long, conflicts_with = "output")]
        no_log: bool,
        /// Encoding of the log's messages.
        #[arg(long, value_enum, default_value_t = LogEncoding::library_default(), conflicts_with = "no_log")]
        encoding: LogEncoding,
        /// Also write every channel as CSV.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Write plots (SVG) and an index page into this directory.
        #[arg(long)]
        report: Option<PathBuf>,
    },
    /// Run two scenarios on the same road and compare them (Tables 5–7 with Variation).
    Compare {
        /// Reference scenario (the paper's linear model).
        a: PathBuf,
        /// Scenario compared against it (the paper's nonlinear model).
        b: PathBuf,
        /// Write overlaid plots and an index page into this directory.
        #[arg(long)]
        report: Option<PathBuf>,
    },
    /// Natural frequencies and damped modes of the linearised model (Table 3 layout).
    Modes {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// Override the wheel stiffness (N/m); Table 3 uses 6.24e5.
        #[arg(long)]
        wheel_stiffness: Option<f64>,
    },
    /// Synthesise an ISO 8608 road profile and check its PSD against Gd(n).
    Road {
        /// Road class A–H.
        #[arg(long, default_value_t = format!("{:?}", RoadRequest::default().class))]
        class: String,
        /// Length (m).
        #[arg(long, default_value_t = RoadRequest::default().length)]
        length: f64,
        /// Synthesis method.
        #[arg(long, value_enum, default_value_t = MethodArg::library_default())]
        method: MethodArg,
        /// ChaCha20 seed.
        #[arg(long, default_value_t = RoadRequest::default().seed)]
        seed: u64,
        /// Sample spacing (m).
        #[arg(long, default_value_t = RoadRequest::default().dx)]
        dx: f64,
        /// CSV file for the profile (x, z).
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Fit linear and quadratic wheel stiffness laws to load–deflection data (Table 1).
    FitWheel {
        /// CSV with columns `deflection` (m) and `load` (N).
        data: PathBuf,
    },
    /// Welch PSD, 1/3-octave band levels and peaks of one channel of a log.
    Spectra {
        /// Log file (.mcap or .csv).
        log: PathBuf,
        /// Channel name, e.g. body_acc.
        #[arg(long)]
        channel: String,
        /// Welch segment length (samples) [default: about 10 s of data].
        #[arg(long)]
        nperseg: Option<usize>,
        /// CSV file for the PSD (f, psd).
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Run a grid of scenarios in parallel: results table, plots, ride-limited speed.
    Sweep {
        /// Sweep TOML file (base scenario and axes).
        sweep: PathBuf,
        /// CSV file for the results (one row per run).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Write the a_w-against-speed plot and an index page into this directory.
        #[arg(long)]
        report: Option<PathBuf>,
        /// Worker threads [default: all cores].
        #[arg(long)]
        threads: Option<usize>,
        /// Print each row on stdout as one JSON line as soon as it is done (in grid
        /// order), then one line with the summary; memory stays flat in the number of runs.
        #[arg(long)]
        json_lines: bool,
    },
    /// Where a measured run departs from the model, which unmodelled effect causes it, and
    /// how far the gap shrinks once it is added (judged on a held-out run).
    Diagnose(diagnose::DiagnoseArgs),
    /// Make measured-like runs from a hidden truth (nominal model + one effect), with the
    /// answers kept apart, to check `frw diagnose` blind.
    Twin(twin::TwinArgs),
    /// Choose the road wheel's stiffness law and the suspension for a mission: the Pareto
    /// front of ride against wheel load (and shock), by particle swarm.
    Design(design::DesignArgs),
    /// Validate a scenario without running it.
    Check {
        /// Scenario TOML file.
        scenario: PathBuf,
    },
}

fn main() -> ExitCode {
    if let Err(e) = frw_core::check_cpu() {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    let cli = Cli::parse();
    match commands::dispatch(cli.command, cli.json) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
