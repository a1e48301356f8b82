"""The shared top layer: message types, zenoh key expressions, nodes, launcher and CLI."""
