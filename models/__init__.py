"""ShockLab simulation engine: quarter-car models of a car on a phase-angle test stand."""
