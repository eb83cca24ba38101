"""The `pigi` command line: wires the services together."""
