//! `fdi identify`.

use crate::args::IdentifyArgs;
use anyhow::{bail, Context};
use lti::IoRecord;
use sysid::IdentifyParams;

pub fn run(args: &IdentifyArgs) -> anyhow::Result<()> {
    if let Some(plot) = &args.plot {
        crate::plot::check_extension(plot)?;
    }
    crate::io::with_records(
        &args.data,
        &args.inputs,
        &args.outputs,
        args.columns.as_deref(),
        args.dt,
        |io, dt| run_on(args, io, dt),
    )
}

fn run_on(args: &IdentifyArgs, io: &[IoRecord<'_>], dt: f64) -> anyhow::Result<()> {
    let Some(hz) = args.resample else {
        return identify_on(args, io, dt, None);
    };
    let k = lti::resample::factor(dt, hz).context("--resample")?;
    eprintln!(
        "resampled from {:.6} Hz to {hz} Hz (zero-phase low-pass at {:.1} Hz, one sample in {k})",
        1.0 / dt,
        lti::resample::CUTOFF * 0.5 * hz
    );
    sysid::with_decimated(io, k, |down| {
        identify_on(args, down, dt * k as f64, Some((k, dt)))
    })
}

fn identify_on(
    args: &IdentifyArgs,
    io: &[IoRecord<'_>],
    dt: f64,
    resampled_from: Option<(usize, f64)>,
) -> anyhow::Result<()> {
    let params = IdentifyParams {
        order: args.order,
        observer_order: args.observer_order,
        alpha: args.alpha,
        beta: args.beta,
        data_correlation: args.era_dc,
        okid: okid::OkidParams {
            initial_state: if args.from_rest {
                okid::InitialState::Rest
            } else {
                okid::InitialState::Unknown
            },
            solver: match args.solver {
                crate::args::SolverArg::Auto => okid::Solver::Auto,
                crate::args::SolverArg::Cholesky => okid::Solver::Cholesky,
                crate::args::SolverArg::Spectral => okid::Solver::Spectral,
                crate::args::SolverArg::Orthogonal => okid::Solver::Orthogonal,
            },
            ..Default::default()
        },
        mode_band: if args.single_band {
            sysid::ModeBand::Records
        } else {
            sysid::ModeBand::Auto
        },
        keep_offsets: args.keep_offsets,
        repair_spikes: args.repair_spikes,
        skip_spikes: false,
    };
    let files = args
        .data
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let spin =
        crate::progress::spinner("identifying: OKID (Gram matrix, least squares), ERA, modes, fit");
    let mut id = sysid::identify(io, dt, args.inputs.clone(), args.outputs.clone(), &params)
        .with_context(|| format!("identifying a model from {files}"))?;
    id.resampled_from = resampled_from;

    spin.finish_and_clear();
    crate::report::identification(&id);
    if crate::progress::verbose() {
        crate::report::identification_details(&id);
        crate::report::timings("identify", &id.timings);
    }
    if let Some(unstable) = id.instability() {
        let message = crate::words::instability(&unstable);
        if args.strict {
            bail!("{message} (--strict: no model written)");
        }
        eprintln!("warning: {message}");
    }
    crate::io::write_model(&args.out, &id, &args.data)?;
    if let Some(plot) = &args.plot {
        let s = &id.settings;
        let nyquist = 0.5 / dt;
        let fmax = match args.fmax {
            Some(f) if f.is_finite() && f > 0.0 => f.min(nyquist),
            Some(f) => bail!("--fmax {f}: a frequency above 0 Hz is expected"),
            None => id
                .physical_modes
                .iter()
                .map(|m| 1.5 * m.frequency_hz)
                .fold(0.0, f64::max)
                .min(nyquist),
        };
        let fmax = if fmax > 0.0 { fmax } else { nyquist };
        // The sweep identification made for the physical modes; computed here only when it
        // made none (ERA/DC).
        let computed;
        let stab = match &id.stabilization {
            Some(stab) => stab,
            None => {
                let usable = id
                    .hankel_singular_values
                    .iter()
                    .filter(|v| **v > 0.0)
                    .count();
                let (rows, cols) = (s.alpha * id.model.q(), s.beta * id.model.r());
                let orders = sysid::order_sweep(usable.min(sysid::sweep_max(rows, cols)));
                let spin = crate::progress::spinner("stabilization diagram");
                computed =
                    era::stabilization::stabilization(&id.markov, s.alpha, s.beta, &orders, dt)
                        .context("computing the stabilization diagram")?;
                spin.finish_and_clear();
                &computed
            }
        };
        let name = args
            .data
            .iter()
            .filter_map(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .collect::<Vec<_>>()
            .join(", ");
        crate::plot::identification(
            plot,
            &format!("identification from {name}"),
            &id.hankel_singular_values,
            s.order,
            stab,
            &id.physical_modes,
            fmax,
        )?;
        eprintln!("wrote {}", plot.display());
    }
    Ok(())
}
