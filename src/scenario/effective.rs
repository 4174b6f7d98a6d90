//! The effective scenario: a [`Scenario`] written back as the TOML document
//! it would be read from, in edge units and with every default given. Each
//! edge value is chosen so that converting it to SI gives back the stored
//! value bit for bit, so the document reads back to an equal scenario.

use super::crack::CrackTable;
use super::daq::DaqTable;
use super::imbalance::ImbalanceTable;
use super::noise::NoiseTable;
use super::probes::ProbesTable;
use super::run::RunTable;
use super::schema::ScenarioFile;
use super::speed::SpeedTable;
use super::units::{DEG, MM, MV, UM, V_PER_MM};
use super::{NoiseLevel, Scenario, SpeedPlan, misalignment, rub, runout, tap};

impl Scenario {
    /// The effective scenario (after overrides) as a TOML document in edge
    /// units, with every default written out. [`Scenario::from_toml`] reads
    /// it back to an equal scenario (apart from `text` and `overrides`):
    /// each edge value is chosen so that converting it to SI gives back the
    /// stored value bit for bit.
    pub fn to_toml(&self) -> String {
        let crack = CrackTable::effective(&self.crack);
        let mut speed = SpeedTable {
            start_from: match self.speed {
                SpeedPlan::Tap { .. } => None,
                _ => Some(self.start_from.name()),
            },
            ..SpeedTable::default()
        };
        speed.profile = self.speed.name();
        match &self.speed {
            SpeedPlan::Ramp {
                start_hz,
                end_hz,
                rate_hz_per_s,
            } => {
                speed.start_hz = Some(*start_hz);
                speed.end_hz = Some(*end_hz);
                speed.rate_hz_per_s = Some(*rate_hz_per_s);
            }
            SpeedPlan::Dwell {
                levels_hz,
                settle_s,
                record_s,
                transition_rate_hz_per_s,
            } => {
                speed.speeds_hz = Some(levels_hz.clone());
                speed.settle_s = Some(*settle_s);
                speed.record_s = Some(*record_s);
                speed.transition_rate_hz_per_s = Some(*transition_rate_hz_per_s);
            }
            SpeedPlan::Constant {
                speed_hz,
                duration_s,
            } => {
                speed.start_hz = Some(*speed_hz);
                speed.duration_s = Some(*duration_s);
            }
            SpeedPlan::Tap { .. } => {}
        }
        let tap = match (&self.speed, &self.tap) {
            (SpeedPlan::Tap { record_s }, Some(spec)) => {
                Some(tap::TapTable::effective(spec, *record_s))
            }
            _ => None,
        };
        let p = &self.probes;
        let mut noise = NoiseTable {
            adc_bits: Some(self.noise.adc_bits),
            adc_range_v: Some([self.noise.adc_range.0, self.noise.adc_range.1]),
            ..NoiseTable::default()
        };
        match self.noise.level {
            NoiseLevel::TiltRadRms(v) => noise.tilt_rad_rms = Some(v),
            NoiseLevel::GapMRms(v) => noise.gap_um_rms = Some(UM.edge(v)),
            NoiseLevel::VoltageVRms(v) => noise.voltage_mv_rms = Some(MV.edge(v)),
        }
        let file = ScenarioFile {
            name: self.name.clone(),
            seed: Some(self.seed),
            rig: self.rig_table.clone(),
            crack,
            imbalance: ImbalanceTable {
                mass_eccentricity_kg_m: Some(self.imbalance.mass_eccentricity),
                phase_deg: Some(DEG.edge(self.imbalance.phase)),
            },
            speed,
            probes: ProbesTable {
                radius_mm: Some(MM.edge(p.radius)),
                angles_deg: Some(p.angles.iter().map(|&a| DEG.edge(a)).collect()),
                gap_mm: Some(MM.edge(p.gap)),
                sensitivity_v_per_mm: Some(V_PER_MM.edge(p.sensitivity)),
                linear_range_mm: Some([MM.edge(p.linear_range.0), MM.edge(p.linear_range.1)]),
            },
            noise,
            daq: DaqTable {
                sample_rate_hz: Some(self.daq.sample_rate),
                block_size: Some(self.daq.block_size),
                truth_rate_hz: Some(self.daq.truth_rate),
            },
            run: RunTable {
                on_unstable: Some(self.on_unstable.name()),
            },
            as_built: self.as_built_table.to_toml(),
            runout: runout::RunoutTable::effective(&self.as_built.probes.runout),
            tap,
            misalignment: self
                .misalignment
                .as_ref()
                .map(misalignment::MisalignmentTable::effective),
            rub: self.rub.as_ref().map(rub::RubTable::effective),
        };
        // Every field is a plain number, string or array, which TOML can
        // always represent.
        toml::to_string(&file).expect("a scenario serializes to TOML")
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{GFC, assert_round_trip, with};
    use super::super::*;

    #[test]
    fn round_trips_through_to_toml() {
        assert_round_trip(&with(&[]).unwrap());
        assert_round_trip(
            &with(&[
                "seed=42",
                "rig.preset=paper-inboard",
                "rig.shaft_length_mm=80.3",
                "crack.model=notch",
                "crack.location_mm=12.7",
                "crack.depth_pct=33.3",
                "imbalance.mass_eccentricity_kg_m=2.5e-5",
                "imbalance.phase_deg=-37.3",
                "probes.angles_deg=[10.1, 130.7, 250.3]",
                "probes.radius_mm=33.3",
                "probes.gap_mm=1.11",
                "probes.sensitivity_v_per_mm=7.7",
                "probes.linear_range_mm=[0.3, 2.1]",
                "noise.tilt_rad_rms=0.0",
                "noise.adc_bits=0",
                "daq.truth_rate_hz=100",
                "run.on_unstable=record",
                "speed.start_from=rest",
            ])
            .unwrap(),
        );
        let mut gap = GFC.replace("tilt_rad_rms = 1e-5", "gap_um_rms = 0.33");
        assert_round_trip(&Scenario::from_toml(&gap, "t", &[]).unwrap());
        gap = GFC.replace("tilt_rad_rms = 1e-5", "voltage_mv_rms = 2.7");
        assert_round_trip(&Scenario::from_toml(&gap, "t", &[]).unwrap());
        assert_round_trip(&with(&["crack.model=none"]).unwrap());
        assert_round_trip(&with(&["crack.c45=table"]).unwrap());
        let dwell = GFC.replace(
            "end_hz = 70.0\nrate_hz_per_s = 0.25",
            "end_hz = 54.5\nstep_hz = 0.05\nsettle_s = 3\nrecord_s = 2",
        );
        let dwell = dwell.replace(
            "profile = \"ramp\"\nstart_hz = 45.0",
            "profile = \"dwell\"\nstart_hz = 53.5",
        );
        let s = Scenario::from_toml(&dwell, "t", &[]).unwrap();
        assert_round_trip(&s);
        let constant = GFC.replace(
            "profile = \"ramp\"\nstart_hz = 45.0\nend_hz = 70.0\nrate_hz_per_s = 0.25",
            "profile = \"constant\"\nstart_hz = 53.9\nduration_s = 2",
        );
        assert_round_trip(&Scenario::from_toml(&constant, "t", &[]).unwrap());
    }
}
