"""Studies on the human model: recordings (§2.2), the virtual lab session, sweeps and cohorts."""
