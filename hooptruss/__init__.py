"""Independent verification models of the spacecraft with the hoop-truss antenna."""
