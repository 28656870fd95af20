"""FMU export: the generic pythonfmu adapter; built .fmu files land here."""
