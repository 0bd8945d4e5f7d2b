"""Hop dynamics (paper section 4): geometry, contact, motor, multibody model, integrator, hop simulation."""
