"""Model-discrepancy workflow: which physical effect the vehicle model misses on recordings.

Method
------
1. Where. Every recording is replayed on the base model (its own plate motion, its
   stand's plate mass) and both go through the measurement's own curve extraction.
   Features (features.py), per run-down cycle in 3-20 Hz: Phi, Phi_m, ln|F_dz/zeta|, the
   complex 2nd and 3rd harmonics of F_dz relative to its fundamental, the contact-loss
   fraction; per recording: Phi_min and the EUSAMA adhesion (4-18 Hz). Residuals are
   divided by the measured scatter (a noise model pooled over the cycles). Weights: 1/2
   each for Phi and Phi_m (the same force noise, nearly the same information), 1 for
   the others. The base model's residual regions by feature and band (where.py) say
   where it misses, in numbers and words.
2. Name. Candidates (candidates.py): structural sliding_friction (with Ats1),
   wheel_hop, damper_power_law, progressive_spring, tyre_nonlinearity; parametric
   tyre_stiffness (k2 scale), unsprung_mass (m2), sprung_mass (m1), plate_mass (m3, the
   plate's true mass while the stand corrects with the believed one); an effect the
   base already has is offered again with its parameter free (a mis-set friction is
   re-fitted); sensor channel_delay (the force channel's lag) and mains_interference
   (hum on the force channel), faults of the stand rather than the car (sensors.py).
   Each is fitted
   jointly on all recordings with a damper scale per recording (estimator.py) and
   scored by BIC with an effective-sample-size correction; forward selection names the
   best one while it beats the current model by `selection.MARGIN`, then a backward pass
   drops effects made redundant (selection.py).
3. Add and show. The enlarged model is saved as a vehicle file with its lineage
   (model_file.py); gap before and after, per feature, and the curves of measurement,
   base and enlarged model are in the result (engine.py, result.py).

One engine, two plug-ins: the selection (selection.py) and the result (engine.py) are
generic over the thing being fitted; the vertical workflow above (workflow.py) and the
lateral one on W_y with a MacPherson corner (lateral.py) are plug-ins of it.
"""
