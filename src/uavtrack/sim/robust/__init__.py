"""The batched engine of the robustness campaign (thesis Ch. 5; docs/theory/robustness-campaign.md).

- :mod:`.corner_plants`: the truth plants of a chunk of corners, with their delay models;
- :mod:`.linear_form`: a saturating controller's linear form, found by probing it;
- :mod:`.engine`: closed-loop matrices, spectral radii and the saturating simulation of the corners;
- :mod:`.kernel`: the same simulation fused into one numba-compiled loop (``[fast]`` extra).

Nothing is imported here, so that importing one module does not load numba.
"""
