"""The simulated world: the two plants behind the same ports, their checks and helpers.

- `impulse_plant`: ImpulsePlant, the paper's simulator (Eqs 45-49, 65-84) as a LeafSystem;
- `drake_plant`: DrakePlant, the same robot on Drake's MultibodyPlant (SAP);
- `divergence`: when a state has diverged, and why (both plants);
- `verify`: DynamicsVerifier, the Newton-Euler H and b against MultibodyPlant while running;
- `joint_pd`: a joint PD hold for either plant.

Imports: pydrake.systems, pydrake.multibody, biped_drake.model, biped_drake.contact.
"""
