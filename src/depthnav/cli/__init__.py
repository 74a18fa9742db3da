"""Command-line interface: one module per command, each parsing arguments, building one
config and calling one library function (no algorithm code here)."""
