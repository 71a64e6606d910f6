//! The final stage: datasets, setups, input combinations, tables, figures, report (issue 6; in progress).
