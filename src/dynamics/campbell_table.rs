//! The Campbell table: for each shaft speed of a list, the first two
//! forward and backward natural frequencies in the inertial frame and
//! whether the damped rotor is stable there, and the first speed at which it
//! is not (rotating damping destabilises the rotor above its forward
//! critical speed). The `campbell` command prints it or writes it as CSV.

use serde::Serialize;

use super::{Campbell, Rotor, Whirl};
use crate::error::{Error, Result};

/// Highest shaft speed of a table [Hz].
pub const SPEED_MAX_HZ: f64 = 10_000.0;

/// One speed of the table (a CSV row).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CampbellRow {
    pub speed_hz: f64,
    /// NaN where the branch does not exist at this speed.
    pub forward_1_hz: f64,
    pub backward_1_hz: f64,
    pub forward_2_hz: f64,
    pub backward_2_hz: f64,
    pub stable: bool,
}

/// The table over a list of speeds, with the diagram it was read from (for
/// the plot).
#[derive(Debug, Clone)]
pub struct CampbellTable {
    pub campbell: Campbell,
    pub rows: Vec<CampbellRow>,
}

impl CampbellTable {
    /// The table of `rotor` at `speeds_hz`, each between 0 and
    /// [`SPEED_MAX_HZ`] (errors name the field `speeds_hz`). At rest (0 Hz)
    /// the rotor counts as stable: rotating damping needs rotation.
    pub fn new(rotor: &Rotor, speeds_hz: &[f64]) -> Result<Self> {
        if let Some(bad) = speeds_hz
            .iter()
            .find(|s| !(0.0..=SPEED_MAX_HZ).contains(*s))
        {
            return Err(Error::range(
                "speeds_hz",
                bad,
                "speeds must be between 0 and 10000 Hz",
            ));
        }
        let campbell = rotor.campbell(speeds_hz);
        let branch = |w, k| campbell.branch(w, k);
        let (f1, b1) = (branch(Whirl::Forward, 0), branch(Whirl::Backward, 0));
        let (f2, b2) = (branch(Whirl::Forward, 1), branch(Whirl::Backward, 1));
        let rows = speeds_hz
            .iter()
            .enumerate()
            .map(|(i, &speed_hz)| CampbellRow {
                speed_hz,
                forward_1_hz: f1[i],
                backward_1_hz: b1[i],
                forward_2_hz: f2[i],
                backward_2_hz: b2[i],
                stable: speed_hz <= 0.0 || rotor.stability(speed_hz).stable,
            })
            .collect();
        Ok(CampbellTable { campbell, rows })
    }

    /// The first speed of the table at which the rotor is unstable.
    pub fn first_unstable_hz(&self) -> Option<f64> {
        self.rows.iter().find(|r| !r.stable).map(|r| r.speed_hz)
    }

    /// The runs of unstable rows as speed ranges, each reaching half
    /// a step into its stable neighbours (where the boundary lies, to the
    /// table's resolution).
    pub fn unstable_ranges_hz(&self) -> Vec<(f64, f64)> {
        let rows = &self.rows;
        let mut ranges = Vec::new();
        let mut i = 0;
        while i < rows.len() {
            if rows[i].stable {
                i += 1;
                continue;
            }
            let start = i;
            while i < rows.len() && !rows[i].stable {
                i += 1;
            }
            let speed = |k: usize| rows[k].speed_hz;
            let from = if start > 0 {
                0.5 * (speed(start - 1) + speed(start))
            } else {
                speed(start)
            };
            let to = if i < rows.len() {
                0.5 * (speed(i - 1) + speed(i))
            } else {
                speed(i - 1)
            };
            ranges.push((from, to));
        }
        ranges
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crack::{C45Convention, Crack, CrackModel};
    use crate::rig::Rig;

    fn rotor() -> Rotor {
        let rig = Rig::paper();
        let crack = Crack::new(CrackModel::Gfc, 40.0, 6.35, C45Convention::Full, &rig).unwrap();
        Rotor::new(&rig, &crack).unwrap()
    }

    #[test]
    fn speeds_outside_the_range_name_the_field() {
        let e = CampbellTable::new(&rotor(), &[0.0, 10_001.0]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "speeds_hz = 10001 is out of range: speeds must be between 0 and 10000 Hz"
        );
    }

    #[test]
    fn the_first_unstable_speed_is_the_first_row_that_is_not_stable() {
        let speeds: Vec<f64> = (0..=200).map(f64::from).collect();
        let t = CampbellTable::new(&rotor(), &speeds).unwrap();
        assert_eq!(t.rows.len(), speeds.len());
        assert!(t.rows[0].stable, "at rest");
        match t.first_unstable_hz() {
            Some(hz) => assert!(
                t.rows
                    .iter()
                    .take_while(|r| r.speed_hz < hz)
                    .all(|r| r.stable)
            ),
            None => assert!(t.rows.iter().all(|r| r.stable)),
        }
        // Every row inside a range is unstable and every row outside stable;
        // a range starts half a 1 Hz step before its first unstable row.
        let ranges = t.unstable_ranges_hz();
        for r in &t.rows {
            let inside = ranges
                .iter()
                .any(|&(a, b)| r.speed_hz > a && r.speed_hz <= b);
            assert_eq!(inside, !r.stable, "{} Hz in {ranges:?}", r.speed_hz);
        }
        if let (Some(hz), Some(&(from, _))) = (t.first_unstable_hz(), ranges.first()) {
            assert_eq!(from, hz - 0.5);
        }
    }
}
