//! Publication figures: the paper's flow curves (Figures 2, 4, 5) from a
//! sweep summary, a snapshot coloured by height (Figure 3), coarse-grained
//! profiles and their kymographs in time, the order parameters' evolution,
//! where layering happens (the diagram in shear rate and volume fraction), the studies' figures and
//! `cg fit`'s data against its model, one file per family over one chart
//! engine ([`chart`]). Every figure is written as PNG and SVG.

mod chart;
mod fit;
mod flow;
mod kymograph;
mod layering;
mod order;
mod profiles;
mod snapshot;
mod study;

pub use chart::companion;
pub use fit::fit_figure;
pub use flow::{flow_curves, paper_flow};
pub use kymograph::kymograph;
pub use layering::layering_diagram;
pub use order::order_evolution;
pub use profiles::{layer_profiles, profiles};
pub use snapshot::snapshot;
pub use study::{CostChart, CostPoint, cost_accuracy, width_plateau};
