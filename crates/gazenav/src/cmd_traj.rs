//! `gazenav traj ...`: trajectory prediction on ETH/UCY. The work is done by `gazenav_traj`;
//! this module only parses arguments and prints.
//!
//! `traj eval` takes its predictor from the `predictor` argument group; today that is
//! `--model {cv,linear}`. A trained model (`--run RUN`) joins the group as a second, mutually
//! exclusive member, and `traj train` becomes a second variant of [`TrajCommand`].

use std::path::PathBuf;

use anyhow::Context;
use clap::{ArgGroup, Args, Subcommand, ValueEnum};
use gazenav_traj::bench::render_table;
use gazenav_traj::{eval_baseline, Baseline};

/// Arguments of `gazenav traj`.
#[derive(Debug, Clone, Args)]
pub struct TrajArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: TrajCommand,
}

/// `gazenav traj` subcommands.
#[derive(Debug, Clone, Subcommand)]
pub enum TrajCommand {
    /// ADE/FDE on the held-out scene of each leave-one-scene-out fold.
    Eval(TrajEvalArgs),
}

/// A baseline predictor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// Constant velocity (last observed displacement).
    Cv,
    /// Least-squares line through the 8 observed positions.
    Linear,
}

/// A fold (held-out scene), or all five.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FoldArg {
    /// ETH (BIWI eth).
    Eth,
    /// Hotel (BIWI hotel).
    Hotel,
    /// UCY students001 + students003.
    Univ,
    /// UCY zara01.
    Zara1,
    /// UCY zara02.
    Zara2,
    /// All five, and their mean.
    All,
}

impl FoldArg {
    /// The fold's name as `gazenav_traj` spells it.
    pub fn name(&self) -> &'static str {
        match self {
            FoldArg::Eth => "eth",
            FoldArg::Hotel => "hotel",
            FoldArg::Univ => "univ",
            FoldArg::Zara1 => "zara1",
            FoldArg::Zara2 => "zara2",
            FoldArg::All => "all",
        }
    }
}

/// Arguments of `gazenav traj eval`.
#[derive(Debug, Clone, Args)]
#[command(group(ArgGroup::new("predictor").required(true).args(["model"])))]
pub struct TrajEvalArgs {
    /// ETH/UCY folder with <scene>/{train,val,test}/*.txt (e.g. ../shared/data/ethucy).
    #[arg(long)]
    pub data: PathBuf,
    /// Baseline predictor.
    #[arg(long, value_enum)]
    pub model: Option<ModelArg>,
    /// Which fold(s) to evaluate.
    #[arg(long, value_enum, default_value = "all")]
    pub fold: FoldArg,
    /// Print {"folds":[{"name","ade","fde"}],"mean":{"ade","fde"}} as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `gazenav traj ...`.
pub fn run(args: TrajArgs) -> anyhow::Result<()> {
    match args.command {
        TrajCommand::Eval(a) => run_eval(a),
    }
}

fn run_eval(a: TrajEvalArgs) -> anyhow::Result<()> {
    let model = a.model.context("--model is required")?;
    let (baseline, name) = match model {
        ModelArg::Cv => (Baseline::Cv, "cv"),
        ModelArg::Linear => (Baseline::Linear, "linear"),
    };
    let r = eval_baseline(&a.data, baseline, a.fold.name())?;
    if a.json {
        println!("{}", serde_json::to_string(&r).context("serialising the results")?);
    } else {
        print!("{}", render_table(name, &r));
    }
    Ok(())
}
