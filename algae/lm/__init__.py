"""The language-model layer: prompt rendering, backends, the response cache and parsing."""
