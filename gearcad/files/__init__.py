"""Files and processes: reading templates, and writing outputs under the output root.

This layer sits just above the numeric core (:mod:`gearcad.core`), which computes and never
touches a file: :mod:`gearcad.files.templates` reads TOML templates (the checks a file needs
before it is parsed), :mod:`gearcad.files.outputs` resolves the output root, writes files and
folders atomically, holds the per-design lock and puts back what an interrupted run left.
"""
