"""Lumped thermal model (paper section 3): radiator fluxes, equilibrium, thresholds, histories."""
