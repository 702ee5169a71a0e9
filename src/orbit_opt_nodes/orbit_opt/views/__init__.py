"""What a transfer looks like: `record` (a record's times and chi for the messages), `scene`
(polylines per arc type, reference orbits, frames) and `plots` (paper-style PNG figures)."""
