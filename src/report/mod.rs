//! SVG plots and `report.html`, drawn from the files of an output folder (read through
//! [`crate::io`]).

pub mod figures;
pub mod html;
pub mod ride;
pub mod svg;

pub use figures::ReportError;
pub use html::{render, Rendered};
