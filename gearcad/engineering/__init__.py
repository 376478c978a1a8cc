"""Engineering analyses on top of the conjugate analysis: contact stresses and the lubricant
film, tolerance sensitivity, and the analysis summary."""
