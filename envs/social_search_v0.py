"""Social search: several searchers on one graph, each looking for an object, showing emotions.

| Import               | `from envs import social_search_v0`                                  |
|----------------------|----------------------------------------------------------------------|
| Forms                | `parallel_env(**config)` (Parallel), `env(**config)` (AEC)           |
| Agents               | `agents = ["agent_0", ..., "agent_{n-1}"]`, n = `num_agents` (1)     |
| Action Shape         | `()`, or `(2,)` with displays                                        |
| Action Values        | `Discrete(N)`; `MultiDiscrete([N, K])` with displays                 |
| Observation Shape    | `Dict` (below); `(D,)` with `flat_observation`                       |
| Observation Values   | `[0, N]` (nodes, N = not seen), `[0, K]` (labels, K = not seen)      |
| State Shape          | `(3n + objects,)`; `(5n + objects,)` with displays                   |
| State Values         | `[0, N]`                                                             |
| Render Modes         | `human`, `ansi`, `rgb_array`                                         |

N is the number of nodes, K = 8 the number of emotion labels
(:data:`social_affect.emotion.LABELS`: happy, excited, alert, angry, sad, depressed, calm,
relaxed), n the number of agents.

Every keyword has a default, so ``parallel_env()`` is the paper's scenario 1: its 13-node
graph, one agent at node 0, the object at node 5, ``max_cycles=29`` (30 observations),
searching on after the find. The environment is the generative *process* (the true world); it
holds no agent's beliefs.

Actions
-------
"Go to k" for a node k, as in the paper: a move to a neighbour succeeds, any other target
(including the own node) leaves the agent where it is. With ``displays`` the action is a pair
(move target, label index): the label is the emotion the agent shows with this move.

Observations
------------
A ``Dict``, keys in this order:

| Key                  | Space                           | Value                                |
|----------------------|---------------------------------|--------------------------------------|
| `location`           | `Discrete(N)`                   | own node                             |
| `visible`            | `Discrete(2)`                   | 1 if the agent is on its object      |
| `others_labels`      | `MultiDiscrete([K + 1]*(n-1))`  | label each other showed (K: unseen)  |
| `others_locations`   | `MultiDiscrete([N + 1]*(n-1))`  | each other's node now (N: unseen)    |
| `others_label_nodes` | `MultiDiscrete([N + 1]*(n-1))`  | where each seen label was felt       |
| `action_mask`        | `Box(0, 1, (N,), int8)`         | moves that change the node, and stay |

* ``others_labels`` only with ``displays``; ``others_locations`` only with
  ``observe_locations``; ``others_label_nodes`` only with both; ``action_mask`` only with
  ``action_mask=True``.
* The slots list the other agents in index order (agent_1's slots are agent_0, agent_2, ...).
  With one agent there are no others: the slot spaces are ``MultiDiscrete([])`` of shape
  ``(0,)``, so the keys do not depend on the number of agents.
* Which others an agent sees is ``observe_others``: ``"none"``, ``"everyone"``, ``"radius"``
  (within ``radius`` graph hops) or ``"colocated"``. A label is not seen at reset (nothing
  has been shown yet), nor from an agent that finished in an earlier step; an agent finishing
  in this step still acted, so its label and location are seen.
* **Timing of a label**: the label shown with the step-t move was felt at the sender's node at
  t, before the move; the observation that carries it (t + 1) shows where the sender is after
  the move (``others_locations``) and where the label was felt (``others_label_nodes``).
  These three, by slot (the sender), are what the project's theory-of-mind readers read:
  the default ``tom_model = "tracked"`` keeps, per sender, the nodes its labels were felt
  at (a sender who stays on a node while calm reads as one who found the object there);
  ``"like_me"`` reads each label against a stand-in belief and needs only the label and
  its node.
* ``action_mask`` follows PettingZoo's convention (``obs["action_mask"]``, which
  ``action_space.sample(mask)`` and PettingZoo's test utilities read): 1 for the neighbours of
  the own node and for the own node (staying), 0 for the other targets, which are also no-ops.
  With displays the mask is Gymnasium's ``MultiDiscrete`` form, a tuple
  ``(moves (N,), labels (K,))`` in a ``Tuple`` space, every label allowed. (PettingZoo's
  ``TerminateIllegalWrapper`` edits the internals of a native AEC environment; the AEC form
  here is PettingZoo's conversion of the parallel one, which it cannot edit.)
* The observations of a ``reset`` or ``step`` come in a ``dict`` (an
  ``envs.observation_rows.Observations``, a plain ``dict`` subclass), and each agent's
  ``others_*`` entries are row views of one (agents, n - 1) array per key, built fresh for
  that step (no per-agent copies; an observation kept from an earlier step is never changed
  by a later one). Writing into one agent's entry writes into that array only.
* ``flat_observation=True``: the observation is one int64 ``Box`` of length
  ``D = 2 + (n - 1) * (number of others_* keys)``, the keys above laid end to end
  (``envs.social_search.observation_layout``), for wrappers that need a ``Box`` (SuperSuit's
  ``flatten_v0``, ``dtype_v0``, ``frame_stack_v2``); the action mask, if asked for, then goes
  into ``infos["action_mask"]``, as PettingZoo does for observations that are not dicts.

Rewards, terminations, truncations
----------------------------------
Reward ``find_reward`` (+1) in the step an agent first sees its object; an agent that starts
on its object has found it at reset and is paid with the first step (and, with
``terminate_on_find``, terminates then). Agents leave ``agents`` in the step they terminate
or are truncated; after ``max_cycles`` steps every live agent is truncated (an agent
terminating in that very step is terminated, not truncated).

Infos
-----
Python types, never NaN: ``node``, ``found``, ``found_at`` (step of the first find, ``-1`` if
none), ``t`` (steps taken) and ``display`` (label shown this step, ``-1`` if none). With
``info_object_node=True`` also ``object_node``, where the agent's object really is (``-1`` when
absent): ground truth for analysis, off by default so that no policy reading infos is handed
the answer. With ``flat_observation`` and ``action_mask``, ``action_mask``.

State
-----
``state()`` is the whole world as one int64 vector: ``positions`` (n), ``found`` (n, 0/1),
``active`` (n, 0/1), ``object_nodes`` (one per object, N = absent) and, with displays,
``displayed`` (n, K = nothing shown) and ``display_nodes`` (n, where it was felt, N = none).

Seeding
-------
As in Gymnasium: ``reset(seed=s)`` makes the world generator
``social_affect.seeding.world_rng(s)`` (child 0 of ``SeedSequence(s)``, as a runner spawning
world-then-agents streams would); ``reset()`` on a fresh environment seeds from entropy, later
``reset()`` calls continue the stream. Random object placement is the only randomness.

Arguments
---------
``parallel_env(graph="paper", graph_params=None, num_agents=1, start_nodes=0,
objects="shared", object_nodes=<5 on the paper graph, else "random">, observe_others="none",
radius=1, displays=False, observe_locations=False, max_cycles=29, terminate_on_find=False,
find_reward=1.0, action_mask=False, flat_observation=False, info_object_node=False,
render_mode=None, render_agents="labels", render_layout="spring")``

The world's fields are those of :class:`envs.config.SocialSearchConfig` (documented there,
with the table of which experiment-file key each one is). Nodes are integers ``0..N-1`` on
every graph, in the sorted order of the graph's labels, as in experiment files: ``start_nodes``
takes a node, one per agent or ``"spread"`` (agent i at node ``i mod N``), ``object_nodes`` a
node, ``"random"``, ``"absent"`` or None, or one per object. A graph's own labels (``(r, c)``
on a grid) are display only: the ``ansi``/``human`` text view shows them, the ``grid`` layout
places nodes by them, and ``env.world.node_labels[infos[a]["node"]]`` looks one up.
``render_agents`` (``"labels"``: colour by displayed label; ``"names"``: a distinct colour
and name per agent) and ``render_layout`` (``"spring"``, ``"circular"``, ``"grid"`` for grid
graphs) shape the ``rgb_array`` image only (:mod:`envs.rendering`).

Engine
------
The dynamics are pure functions in :mod:`envs.social_search` (``initial_state``,
``step_world``, ``observe``, ``seen_pairs``), which a runner holding its agents in arrays can
drive directly; :mod:`envs.social_search_env` is the PettingZoo shell around them.

Version history
---------------
* v0: first release. Within v0, later additions are opt-in and leave earlier behaviour
  unchanged, except that ``infos["object_node"]`` now needs ``info_object_node=True`` and,
  with displays, ``state()`` gained the ``display_nodes`` block, and ``start_nodes`` and
  ``object_nodes`` take node indices (as experiment files do) instead of the graph's own
  labels (the same on the paper, ring and random graphs). Added: ``others_label_nodes``
  (with displays and locations), ``action_mask``, ``flat_observation``, ``render_agents``,
  ``render_layout``, ``start_nodes="spread"``, ``object_nodes="absent"``.
"""

from .social_search_env import SocialSearchParallelEnv, env, parallel_env, raw_env

__all__ = ["SocialSearchParallelEnv", "env", "parallel_env", "raw_env"]
