//! `fdi identify`.

use crate::args::IdentifyArgs;
use anyhow::{bail, Context};
use okid::IoRecord;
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
            ..Default::default()
        },
    };
    let files = args
        .data
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let spin =
        crate::progress::spinner("identifying: OKID (Gram matrix, least squares), ERA, modes, fit");
    let id = sysid::identify(io, dt, args.inputs.clone(), args.outputs.clone(), &params)
        .map_err(|e| explain(e, args))
        .with_context(|| format!("identifying a model from {files}"))?;

    spin.finish_and_clear();
    crate::report::identification(&id);
    if crate::progress::verbose() {
        crate::report::identification_details(&id);
    }
    if id.spectral_radius >= 1.0 {
        let mut bad: Vec<faer::c64> = id
            .model
            .poles()
            .into_iter()
            .filter(|l| l.norm() >= 1.0 && l.im >= 0.0)
            .collect();
        bad.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
        let shown: Vec<String> = bad
            .iter()
            .take(4)
            .map(|l| {
                let (f, _) = era::pole_frequency_damping(*l, id.model.dt());
                format!("{f:.2} Hz (|lambda| = {:.6})", l.norm())
            })
            .collect();
        let message = format!(
            "the identified model is unstable: {} mode(s) with |lambda| >= 1, the largest at {}{}; usually noise modes at frequencies the inputs do not excite (check the mode table's EMAC); try another --order or a larger --observer-order",
            bad.len(),
            shown.join(", "),
            if bad.len() > 4 { ", ..." } else { "" }
        );
        if args.strict {
            bail!("{message} (--strict: no model written)");
        }
        eprintln!("warning: {message}");
    }
    crate::io::write_model(&args.out, &id, &args.data)?;
    if let Some(plot) = &args.plot {
        let s = &id.settings;
        let usable = id
            .hankel_singular_values
            .iter()
            .filter(|v| **v > 0.0)
            .count();
        let top = (s.order + s.order / 4).max(4).min(usable);
        let step = (top / 60).max(1) * 2;
        let orders: Vec<usize> = (1..).map(|k| k * step).take_while(|&n| n <= top).collect();
        let spin = crate::progress::spinner("stabilization diagram");
        let stab = era::stabilization::stabilization(&id.markov, s.alpha, s.beta, &orders, dt)
            .context("computing the stabilization diagram")?;
        spin.finish_and_clear();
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
            &stab,
            0.5 / dt,
        )?;
        eprintln!("wrote {}", plot.display());
    }
    Ok(())
}

/// Puts channel names on the errors that carry channel indices.
fn explain(e: sysid::SysidError, args: &IdentifyArgs) -> anyhow::Error {
    if let sysid::SysidError::Okid(okid::OkidError::DeadInput { input, what }) = &e {
        return anyhow::anyhow!(
            "input channel {:?} is {what} in every record; OKID cannot identify the influence of an input that does not vary (drop it from --inputs or excite it)",
            args.inputs[*input]
        );
    }
    e.into()
}
