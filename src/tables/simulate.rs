//! The simulate stage's tables: `summary.parquet` (one row per surface × load point × dynamics model) and
//! the crank-angle traces (`traces/surface=<id>/lp<N>_<dynamics>.parquet`, one row per crank step). Column
//! names, units and descriptions are defined once here; the writer (`pipeline::simulate`) and the readers
//! (`analyse`) use these constants.
//!
//! Per-ring columns are a stem and the ring's name from `ringpack.toml` (`h_min_um` + `top` →
//! `h_min_um_top`, [`RingColumn::name`]).

/// A numeric column: name (with its unit suffix), unit (`topo:unit`) and description (`topo:description`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Column {
    /// Column name.
    pub name: &'static str,
    /// Unit string.
    pub unit: &'static str,
    /// Description.
    pub description: &'static str,
}

/// A numeric column per ring, named `<stem>_<ring name>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RingColumn {
    /// Name before the ring's name (with the unit suffix).
    pub stem: &'static str,
    /// Unit string.
    pub unit: &'static str,
    /// Description.
    pub description: &'static str,
}

impl RingColumn {
    /// The column of ring `ring` (its name in `ringpack.toml`).
    pub fn name(&self, ring: &str) -> String {
        format!("{}_{ring}", self.stem)
    }
}

/// A key (text or integer) column: name and description.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KeyColumn {
    /// Column name.
    pub name: &'static str,
    /// Description.
    pub description: &'static str,
}

/// Key: the surface id (as in `surfaces.parquet`).
pub const SURFACE_ID: KeyColumn = KeyColumn {
    name: super::surfaces::SURFACE_ID,
    description: "surface id",
};
/// Key: the load point (Int64, 1-based).
pub const LOAD_POINT: KeyColumn = KeyColumn {
    name: "load_point",
    description: "load point (1-based, pipelines/loadmap.toml)",
};
/// Key: the ring-dynamics model (Utf8: [`DYNAMICS_2D`], later `"3d"`).
pub const DYNAMICS: KeyColumn = KeyColumn {
    name: "dynamics",
    description: "ring dynamics model",
};
/// The 2D ring-dynamics model's value in the [`DYNAMICS`] column.
pub const DYNAMICS_2D: &str = "2d";

/// `summary.parquet`'s value columns, in table order: the load point's conditions, the pack's friction,
/// the per-ring figures (ring by ring), wear, oil consumption, gas, the run's diagnostics,
/// then the surface's parameters from `surfaces.parquet` ([`summary::ROUGHNESS_DESCRIPTION`]).
pub mod summary {
    use super::{Column, RingColumn};

    /// Engine speed.
    pub const SPEED: Column = Column {
        name: "speed_rpm",
        unit: "rpm",
        description: "engine speed",
    };
    /// Engine load.
    pub const LOAD: Column = Column {
        name: "load_pct",
        unit: "%",
        description: "engine load",
    };
    /// Ring-pack mean friction power.
    pub const FRICTION_POWER_TOTAL: Column = Column {
        name: "friction_power_W_total",
        unit: "W",
        description: "ring-pack mean friction power",
    };
    /// Ring-pack FMEP.
    pub const FMEP_TOTAL: Column = Column {
        name: "fmep_bar_total",
        unit: "bar",
        description: "ring-pack friction mean effective pressure",
    };
    /// Mean friction power of a ring.
    pub const FRICTION_POWER: RingColumn = RingColumn {
        stem: "friction_power_W",
        unit: "W",
        description: "mean friction power of the ring",
    };
    /// FMEP of a ring.
    pub const FMEP: RingColumn = RingColumn {
        stem: "fmep_bar",
        unit: "bar",
        description: "friction mean effective pressure of the ring",
    };
    /// Smallest minimum film of a ring.
    pub const H_MIN: RingColumn = RingColumn {
        stem: "h_min_um",
        unit: "um",
        description: "smallest minimum film over the cycle",
    };
    /// Asperity share of a ring's friction work.
    pub const ASPERITY_SHARE: RingColumn = RingColumn {
        stem: "asperity_share",
        unit: "1",
        description: "asperity share of the ring's friction work",
    };
    /// Largest face wear rate of a ring.
    pub const WEAR_RATE: RingColumn = RingColumn {
        stem: "wear_rate_um_h",
        unit: "um/h",
        description: "largest face wear rate (Archard, thesis 2.19)",
    };
    /// Largest lift fraction of a ring.
    pub const MAX_LIFT: RingColumn = RingColumn {
        stem: "max_lift",
        unit: "1",
        description: "largest lift fraction in the groove",
    };
    /// Largest liner wear rate.
    pub const WEAR_RATE_LINER: Column = Column {
        name: "wear_rate_um_h_liner",
        unit: "um/h",
        description: "largest liner wear rate along the stroke (Archard)",
    };
    /// Liner worn volume rate.
    pub const WEAR_VOLUME_LINER: Column = Column {
        name: "wear_volume_mm3_h_liner",
        unit: "mm3/h",
        description: "liner worn volume rate",
    };
    /// Oil evaporated.
    pub const OIL_EVAPORATION: Column = Column {
        name: "oil_consumption_g_h_evaporation",
        unit: "g/h",
        description: "oil evaporated from the liner (thesis 2.22)",
    };
    /// Oil thrown off.
    pub const OIL_THROW_OFF: Column = Column {
        name: "oil_consumption_g_h_throw_off",
        unit: "g/h",
        description: "oil thrown off the top land (thesis 2.23)",
    };
    /// Oil blown up.
    pub const OIL_BLOW_UP: Column = Column {
        name: "oil_consumption_g_h_blow_up",
        unit: "g/h",
        description: "oil blown up through the top-ring gap (thesis 2.24)",
    };
    /// Total oil consumption.
    pub const OIL_TOTAL: Column = Column {
        name: "oil_consumption_g_h_total",
        unit: "g/h",
        description: "total lube-oil consumption",
    };
    /// Mean blow-by.
    pub const BLOWBY: Column = Column {
        name: "blowby_l_min",
        unit: "l/min",
        description: "mean blow-by at 1.013 bar, 20 degC",
    };
    /// Peak 2nd-land pressure.
    pub const P2_PEAK: Column = Column {
        name: "p2_peak_bar",
        unit: "bar",
        description: "peak 2nd-land pressure (absolute)",
    };
    /// RMS 2nd-land pressure.
    pub const P2_RMS: Column = Column {
        name: "p2_rms_bar",
        unit: "bar",
        description: "RMS 2nd-land pressure (absolute)",
    };
    /// Peak cylinder pressure.
    pub const P_CYL_PEAK: Column = Column {
        name: "p_cyl_peak_bar",
        unit: "bar",
        description: "peak cylinder pressure",
    };
    /// Cycles run.
    pub const CYCLES: Column = Column {
        name: "cycles",
        unit: "1",
        description: "cycles run",
    };
    /// Settling cycles behind the case.
    pub const CYCLES_BEFORE: Column = Column {
        name: "cycles_before",
        unit: "1",
        description: "cycles run before these (the settling cycles; 0 when the case ran from the default start)",
    };
    /// Whether the periodicity tolerance was met (1/0).
    pub const PERIODIC: Column = Column {
        name: "periodic",
        unit: "1",
        description: "1 if the periodicity tolerance was met",
    };
    /// Largest relative change of the cycle figures between the last two cycles.
    pub const PERIODIC_CHANGE: Column = Column {
        name: "periodic_change",
        unit: "1",
        description: "largest relative change of a ring's friction work or smallest film, or of the blow-by, between the last two cycles",
    };
    /// Estimated distance of the reported cycle from the periodic state.
    pub const PERIODIC_DISTANCE: Column = Column {
        name: "periodic_distance",
        unit: "1",
        description: "estimated largest relative distance of the reported cycle's figures from their periodic values (Aitken delta-squared over the last three cycles; 0 when periodic, NaN when it cannot be estimated)",
    };
    /// Whether the case is periodic or within the tolerance of its estimated periodic state (1/0).
    pub const NEAR_PERIODIC: Column = Column {
        name: "near_periodic",
        unit: "1",
        description:
            "1 if periodic, or if the estimated distance from the periodic state is within the periodicity tolerance",
    };
    /// Estimated periodic friction power of the pack.
    pub const FRICTION_POWER_TOTAL_LIMIT: Column = Column {
        name: "friction_power_W_total_limit",
        unit: "W",
        description:
            "estimated periodic mean friction power of the pack (the reported cycle's where no estimate exists)",
    };
    /// Estimated periodic blow-by.
    pub const BLOWBY_LIMIT: Column = Column {
        name: "blowby_l_min_limit",
        unit: "l/min",
        description:
            "estimated periodic mean blow-by at normal conditions (the reported cycle's where no estimate exists)",
    };
    /// Oil mass balance of the last cycle.
    pub const OIL_BALANCE: Column = Column {
        name: "oil_balance",
        unit: "1",
        description: "oil mass balance of the last cycle (relative)",
    };
    /// Newton iterations per ring step.
    pub const MEAN_NEWTON_ITERATIONS: Column = Column {
        name: "mean_newton_iterations",
        unit: "1",
        description: "Newton iterations per ring step",
    };
    /// Description of the surface-parameter columns joined from `surfaces.parquet` (names and units as there).
    pub const ROUGHNESS_DESCRIPTION: &str = "surface parameter from surfaces.parquet";
}

/// The traces' value columns, in table order: crank angle and piston, gas, then the per-ring columns
/// (ring by ring).
pub mod traces {
    use super::{Column, RingColumn};

    /// Crank angle.
    pub const CRANK: Column = Column {
        name: "crank_deg",
        unit: "deg",
        description: "crank angle, 0 = firing TDC",
    };
    /// Piston speed.
    pub const PISTON_SPEED: Column = Column {
        name: "piston_speed_m_s",
        unit: "m/s",
        description: "piston speed, positive toward the crank",
    };
    /// Cylinder pressure.
    pub const P_CYL: Column = Column {
        name: "p_cyl_bar",
        unit: "bar",
        description: "cylinder pressure (absolute)",
    };
    /// Pressure of each land above a ring, top land first.
    pub const P_LANDS: [Column; 3] = [
        Column {
            name: "p_top_land_bar",
            unit: "bar",
            description: "top-land pressure (absolute)",
        },
        Column {
            name: "p_2nd_land_bar",
            unit: "bar",
            description: "2nd-land (inter-ring) pressure (absolute)",
        },
        Column {
            name: "p_3rd_land_bar",
            unit: "bar",
            description: "3rd-land pressure (absolute)",
        },
    ];
    /// Blow-by.
    pub const BLOWBY: Column = Column {
        name: "blowby_l_min",
        unit: "l/min",
        description: "blow-by into the crankcase at 1.013 bar, 20 degC",
    };
    /// Blow-back.
    pub const BLOWBACK: Column = Column {
        name: "blowback_l_min",
        unit: "l/min",
        description: "blow-back into the combustion chamber at 1.013 bar, 20 degC",
    };
    /// Minimum film of a ring.
    pub const H_MIN: RingColumn = RingColumn {
        stem: "h_min_um",
        unit: "um",
        description: "minimum film of the ring",
    };
    /// Friction force on a ring.
    pub const FRICTION: RingColumn = RingColumn {
        stem: "friction_N",
        unit: "N",
        description: "friction force on the ring, positive toward the crank (thesis 2.26-2.28)",
    };
    /// Friction power of a ring.
    pub const FRICTION_POWER: RingColumn = RingColumn {
        stem: "friction_power_W",
        unit: "W",
        description: "friction power of the ring",
    };
    /// Hydrodynamic load of a ring.
    pub const LOAD_HYDRO: RingColumn = RingColumn {
        stem: "load_hydro_N",
        unit: "N",
        description: "hydrodynamic load of the ring's film",
    };
    /// Asperity load of a ring.
    pub const LOAD_ASPERITY: RingColumn = RingColumn {
        stem: "load_asperity_N",
        unit: "N",
        description: "asperity contact load (thesis 2.16-2.17)",
    };
    /// Lift fraction of a ring.
    pub const LIFT: RingColumn = RingColumn {
        stem: "lift",
        unit: "1",
        description: "axial position in the groove: 0 lower flank, 1 upper flank",
    };
    /// Twist of a ring.
    pub const TWIST: RingColumn = RingColumn {
        stem: "twist_deg",
        unit: "deg",
        description: "static twist, positive = bottom edge toward the liner (thesis 2.30)",
    };
    /// Groove pressure behind a ring.
    pub const P_BEHIND: RingColumn = RingColumn {
        stem: "p_behind_bar",
        unit: "bar",
        description: "groove pressure behind the ring (absolute)",
    };
    /// Newton iterations of a ring's film step.
    pub const NEWTON_ITERATIONS: RingColumn = RingColumn {
        stem: "newton_iterations",
        unit: "1",
        description: "Newton iterations of the film step",
    };
}
