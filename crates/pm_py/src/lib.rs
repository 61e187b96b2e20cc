//! pm_axis._core: placeholder
