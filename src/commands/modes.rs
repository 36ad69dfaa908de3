//! `railvib modes`: the natural frequencies, labelled for a vehicle, with the car body's FE
//! modal data (`modes.csv`, `modes.json`, and for a vehicle `carbody_modes.csv`,
//! `carbody_shapes.csv`).

use super::{vehicle_line, CommandError, Monitor, Outcome, Source};
use crate::modes::modal::ModalBasis;

/// Computes the modes of the configuration (as many as the harmonic balance would retain,
/// `harmonic_balance.modes`) and builds the table and the files.
pub fn run(
    source: &Source,
    monitor: &mut impl Monitor,
) -> Result<Outcome<ModalBasis>, CommandError> {
    let loaded = source.load()?;
    let job = loaded.job();
    let modes =
        ModalBasis::new(&job.model.system, job.hb.modes).map_err(|e| job.setup_error(&e.into()))?;
    let (text, files) = match loaded.vehicle() {
        Some(v) => {
            monitor.note(&vehicle_line(v));
            crate::output::modes::vehicle(v, &modes, &job.echo)
        }
        None => crate::output::modes::system(&modes, job.model.system.dofs(), &job.echo),
    }?;
    let mut out = Outcome::new(modes, files);
    out.stdout = text;
    Ok(out)
}
