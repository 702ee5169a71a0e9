"""Independent checks of stored and computed solutions: hand-written equations under scipy's
DOP853, sharing nothing with the heyoka propagators or the solvers (enforced by the layer
contracts in .importlinter). `interplanetary` checks two-body chain records, `cr3bp` CR3BP
records; each returns the reasons a record fails ([] = it re-propagates)."""
