"""Saved policies: the two-agent policy (``upper.zip`` + ``lower.zip`` + a manifest) and the joint one.

On disk a policy is one of:

- a *bundle*: one ``.zip`` holding ``manifest.json`` and one SB3 model zip per agent
  (``upper.zip`` and ``lower.zip``; ``joint.zip`` for the single-agent baseline);
- a *folder* with the same files (checkpoints are such folders);
- an SB3 model ``.zip`` as ``model.save`` writes it, for the single-agent DDPG; training adds
  the manifest inside it as ``wsis_manifest.json``, which SB3 ignores, so ``DDPG.load`` still
  reads it;
- a run folder written by ``wsis train``: its final model, else its best model, else its latest
  checkpoint.

The manifest records the decision period ``f``, each agent's observation layout (``local`` and
``global`` columns) and action layout (names and physical ranges), its network architecture,
the system config the policy was trained on, and the versions of sb3_wsis, SB3, torch, Gymnasium,
NumPy and Python.

Loading a policy gives a :class:`~sb3_wsis.hierarchical.saved_policy.loaded_policy.LoadedPolicy`:
it implements the controller interface (``LoadedPolicy.team`` for the evaluation runner) and
SB3's ``predict(obs, state, episode_start, deterministic)`` for ``evaluate_policy`` on
``LoadedPolicy.make_env``.

Security: an SB3 ``.zip`` stores some attributes with cloudpickle, and ``PINNDDPG.load`` (any
``BaseAlgorithm.load``) unpickles them: loading an untrusted file runs arbitrary code
(SB3 issue 1831). By default loading never unpickles: it rebuilds the actor from the manifest
(JSON) and loads the network weights with ``torch.load(weights_only=True)``; that is enough to
evaluate, not to resume training. ``trust_pickle=True`` loads the whole model with SB3's loader;
a bare SB3 zip (no manifest) can only be read that way. A manifest names its model files; each
must be a plain relative path inside the bundle or folder.

One module per job, from the bottom up:

- :mod:`~sb3_wsis.hierarchical.saved_policy.manifest`: what the manifest records, how it is
  built at saving and checked at loading;
- :mod:`~sb3_wsis.hierarchical.saved_policy.saving`: writing a bundle, a folder or an SB3 zip;
- :mod:`~sb3_wsis.hierarchical.saved_policy.agent_loader`: one agent from its model file,
  weights only (rebuilt from the manifest) or, when trusted, with SB3's loader;
- :mod:`~sb3_wsis.hierarchical.saved_policy.loaded_policy`: ``LoadedPolicy``, a loaded
  policy behind the controller interface and SB3's ``predict``, and the compatibility check;
- :mod:`~sb3_wsis.hierarchical.saved_policy.location`: the policy a path names (itself, or a run
  folder's final, best or latest model);
- :mod:`~sb3_wsis.hierarchical.saved_policy.loading`: ``load`` and ``load_policy``,
  reading any of the forms above.

``load``, ``load_policy``, ``save_policy``, ``LoadedPolicy`` and ``check_compatible`` are also
:mod:`sb3_wsis.hierarchical`'s.
"""
