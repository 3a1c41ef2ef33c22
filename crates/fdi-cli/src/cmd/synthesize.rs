//! `fdi synthesize`.

use crate::args::{SynthesizeArgs, VariantArg};
use anyhow::Context;
use imatrix::{SynthesisParams, Variant};
use lti::model_file::ModelFile;

pub fn run(args: &SynthesizeArgs) -> anyhow::Result<()> {
    let file = ModelFile::read(&args.model)?;
    let params = SynthesisParams {
        horizon: args.horizon,
        variant: match args.variant {
            VariantArg::Auto => None,
            VariantArg::Displacement => Some(Variant::Displacement),
            VariantArg::Acceleration => Some(Variant::Acceleration),
        },
        rel_tol: args.rel_tol,
        ..Default::default()
    };
    let det = imatrix::synthesize(&file.model, &params)
        .with_context(|| format!("synthesizing detectors from {}", args.model.display()))?;
    det.write(&args.out)?;
    crate::report::synthesis(&det);
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
