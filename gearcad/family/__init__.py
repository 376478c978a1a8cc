"""Gear families: member templates expanded from a family file and run in parallel."""
