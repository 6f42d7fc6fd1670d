"""Drake LeafSystems of the rig: thin wrappers around the plain functions."""
