//! File formats that IGA users have: GoTools `.g2`, G+Smo XML, IFEM HDF5 results.

pub mod g2;
