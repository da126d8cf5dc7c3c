//! The unit system, stated once.
//!
//! Every quantity in this workspace is in the scaled units of the paper
//! (Table 1 of *(Dis)continuous shear thickening in frictionless granular
//! media?*): length in millimetres (so the mean particle
//! radius is 1 and the mean diameter 2), mass in 1e-9 kg and time in
//! microseconds. Derived units follow:
//!
//! | quantity  | unit                         | SI value of one unit |
//! |-----------|------------------------------|----------------------|
//! | length    | `x_u`                        | 1e-3 m               |
//! | mass      | `m_u`                        | 1e-9 kg              |
//! | time      | `t_u`                        | 1e-6 s               |
//! | velocity  | `x_u / t_u`                  | 1e3 m/s              |
//! | density   | `m_u / x_u^3`                | 1 kg/m^3             |
//! | force     | `m_u x_u / t_u^2`            | 1 N                  |
//! | stiffness | `m_u / t_u^2`                | 1e3 N/m              |
//! | damping   | `m_u / t_u`                  | 1e-3 kg/s            |
//! | stress    | `m_u / (x_u t_u^2)`          | 1e6 Pa               |
//! | energy    | `m_u x_u^2 / t_u^2`          | 1e-3 J               |
//! | shear rate| `1 / t_u`                    | 1e6 1/s              |
//!
//! So the paper's particle density 2000 kg/m^3 is 2000 here, its stiffness
//! 1e8 N/m is 1e5, and its damping 2.159 kg/s is 2159. Temperatures
//! (granular temperature `T_g`) are velocity squared, `(x_u/t_u)^2`.

/// One length unit in metres.
pub const LENGTH_SI: f64 = 1e-3;
/// One mass unit in kilograms.
pub const MASS_SI: f64 = 1e-9;
/// One time unit in seconds.
pub const TIME_SI: f64 = 1e-6;
/// One stress unit in pascals.
pub const STRESS_SI: f64 = MASS_SI / (LENGTH_SI * TIME_SI * TIME_SI);

/// The unit of every column the simulator writes, as stored in the files'
/// metadata (`cg.units`) so a reader never has to guess.
pub const COLUMN_UNITS: &[(&str, &str)] = &[
    ("step", "1"),
    ("time", "t_u = 1e-6 s"),
    ("strain", "1"),
    ("id", "1"),
    ("radius", "x_u = 1e-3 m"),
    ("x", "x_u"),
    ("y", "x_u"),
    ("z", "x_u"),
    ("vx", "x_u/t_u = 1e3 m/s"),
    ("vy", "x_u/t_u"),
    ("vz", "x_u/t_u"),
    ("box_x", "x_u"),
    ("box_y", "x_u"),
    ("box_z", "x_u"),
    ("le_offset", "x_u"),
    ("fx", "m_u x_u/t_u^2 = 1 N"),
    ("bx", "x_u"),
    ("overlap", "x_u"),
    ("p", "m_u/(x_u t_u^2) = 1e6 Pa"),
    ("tau", "m_u/(x_u t_u^2)"),
    ("temperature", "(x_u/t_u)^2"),
    ("coordination", "contacts per particle"),
    ("kinetic_energy", "m_u x_u^2/t_u^2 = 1e-3 J"),
    ("elastic_energy", "m_u x_u^2/t_u^2"),
    ("max_overlap", "x_u"),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stress_unit_is_a_megapascal() {
        // 1e-9 kg / (1e-3 m * 1e-12 s^2) = 1e6 Pa; a relative tolerance of
        // 1e-12 only absorbs the rounding of the three literals.
        assert!((STRESS_SI / 1e6 - 1.0).abs() < 1e-12);
    }
}
