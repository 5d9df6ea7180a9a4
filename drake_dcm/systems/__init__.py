"""Drake LeafSystems: thin adapters over the pure math in `drake_dcm`."""
