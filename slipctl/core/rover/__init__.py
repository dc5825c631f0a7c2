"""The rover model: validated parameter dataclasses, presets and the El-Dorado II preset."""
