"""RIDER's hyper-parameters and training budgets, in one documented place.

`RiderConfig` fixes the networks and the losses: it is saved inside every checkpoint, so a
planner always rebuilds the exact networks it was trained with. `Budget` fixes how much
data is collected and how many updates are made; "quick" is for tests (well under 2 minutes),
"full" is the shipped checkpoint's budget and is bounded by wall-clock minutes.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

CHECKPOINT_FORMAT = 1  # bump when the saved layout or the network shapes change incompatibly


ACTOR_GRADIENTS = ("dynamics", "reinforce")


@dataclass(frozen=True)
class RiderConfig:
    # --- latent space (T_u and D_v) ---
    latent_dim: int = 32  # q, size of the traversability representation z
    min_std: float = 0.1  # floor on the std of every latent Gaussian (keeps KL finite)
    max_std: float = 1.0  # ceiling, so the entropy bonus cannot blow the std up
    image_channels: int = 8  # width of the first camera conv (then 2x, 2x); 16 doubled the update cost
    elevation_channels: int = 16  # width of the first elevation conv
    embed_dim: int = 192  # encoder's fused feature size before the Gaussian
    state_hidden: int = 64  # MLP width over RobotState.vector()
    depth_range: float = 10.0  # metres (the camera's range); depth is divided by this and clipped to [0, 1]
    elevation_scale: float = 1.0  # metres; elevation is divided by this and clipped to [-2, 2]
    gru_hidden: int = 128  # D_v's GRU width
    head_hidden: int = 128  # width of the prediction heads
    # --- loss (1): KL(T_u || D_v) over windows of L steps ---
    window: int = 16  # L, steps per training window (2.1 s at 7.5 Hz)
    kl_weight: float = 0.1  # scale of the KL terms against the head losses (they are small numbers)
    kl_warmup: int = 200  # world-model updates over which the KL weight ramps from 0 to kl_weight
    kl_balance: float = 0.8  # weight of the prior-side KL (trains D_v toward T_u); 1 - it trains T_u
    free_nats: float = 1.0  # free bits: KL below this (per step, summed over z) is not penalised
    overshoot_weight: float = 0.5  # weight of the open-loop (multi-step) KL, eq. (1) as written
    entropy_weight: float = 1e-4  # the "- E[entropy(T_u)]" term of eq. (1), kept small (Adam turns a
    # steady small gradient on the std into full-size steps: 1e-3 widened z until noise drowned it)
    head_prior_weight: float = 0.25  # heads also fit on one-step prior samples (imagined states)
    # head loss scales (additions to the paper: targets that reach the encoder)
    motion_weight: float = 1.0
    clearance_weight: float = 1.0
    obstacle_weight: float = 1.0
    continuation_weight: float = 1.0
    speed_weight: float = 0.5
    continuation_pos_weight: float = 20.0  # failures are rare; weight them in the BCE
    clearance_cap: float = 5.0  # metres; sector clearance beyond this is "free"
    # --- emulated rehearsals, eq. (3) ---
    horizon: int = 15  # H, imagined steps (2 s at 7.5 Hz)
    gamma: float = 0.97
    lam: float = 0.95  # lambda-return mixing
    actor_entropy: float = 3e-3  # weight of the action-entropy bonus
    # How the actor's gradient is estimated. "reinforce" is eq. (3) as written: score function
    # ln p(a) times the advantage over the critic. "dynamics" backpropagates the lambda-return
    # through D_v, the heads and the reparameterised action (DreamerV1's estimator for continuous
    # actions); measured on the 28-min checkpoint of the REINFORCE run, its actor scored -0.47 in
    # its own model where a constant full-speed command scored +5.3.
    actor_gradient: str = "dynamics"
    actor_hidden: int = 128
    critic_hidden: int = 128
    critic_ema: float = 0.02  # target critic update rate
    fail_penalty: float = 3.0  # reward at a predicted failure (addition: the paper ends the episode)
    # r_goal counted in metres per second of progress (d^{t-1} - d^t times model_hz). The paper
    # gives no step length; per 7.5 Hz step, full speed earned 0.4 m x lambda_1 = 0.04 against up
    # to 0.7 for alignment and -1/d per obstacle within d_min, and the 60-min actor stood still.
    goal_reward_per_second: bool = True
    waypoint_radius: float = 2.0  # metres; imagined progress stops counting inside it
    goal_feature_range: float = 20.0  # metres; waypoint distance is divided by this and clipped
    reverse_fraction: float = 0.0  # v ranges over [-fraction * max_speed, max_speed]; 0: forward only,
    # since the camera looks forward: at 0.25 the 60-min actor learned to reverse, driving blind
    # --- optimisation (Adam) ---
    model_lr: float = 6e-4
    actor_lr: float = 2e-4
    critic_lr: float = 4e-4
    grad_clip: float = 100.0
    # the robot's limits the actor is scaled to (the task's values override at execution)
    max_speed: float = 3.0
    max_omega: float = 2.0
    # D_v's step: one model step per 1 / model_hz seconds. Training collects frames at this rate
    # (commands at twice it, each held for two ticks): sensors are the simulator's main cost,
    # and between frames D_v carries the latent, as at execution.
    model_hz: float = 7.5
    collect_control_hz: float = 15.0

    def __post_init__(self) -> None:
        if self.actor_gradient not in ACTOR_GRADIENTS:  # a typo must not silently mean REINFORCE
            raise ValueError(f"actor_gradient must be one of {', '.join(ACTOR_GRADIENTS)}, "
                             f"got {self.actor_gradient!r}")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> RiderConfig:
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in known})


@dataclass(frozen=True)
class Budget:
    """How much to collect and fit. Rounds alternate collection and fitting."""

    name: str
    rounds: int  # upper bound on collection/fit rounds
    max_minutes: float  # wall-clock bound; training stops after the round that passes it
    episodes_per_round: int
    episode_seconds: float  # simulated seconds of one collection episode (short, random start)
    seed_rounds: int  # first rounds collect with the pursuit/expert controller plus noise
    model_updates: int  # world-model gradient steps per round
    behavior_updates: int  # actor-critic gradient steps per round
    imagination_starts: int  # start states per actor-critic batch
    replay_steps: int  # replay capacity in control steps (oldest episodes dropped)
    route_length: float  # metres of each collection route (random segment of the train route)
    batch_windows: int  # windows of L steps per world-model batch (and imagination starts / L)


BUDGETS: dict[str, Budget] = {
    "quick": Budget(name="quick", rounds=2, max_minutes=1.5, episodes_per_round=1, episode_seconds=6.0,
                    seed_rounds=1, model_updates=8, behavior_updates=6, imagination_starts=64,
                    replay_steps=2_000, route_length=25.0, batch_windows=4),
    "full": Budget(name="full", rounds=400, max_minutes=50.0, episodes_per_round=4, episode_seconds=25.0,
                   seed_rounds=3, model_updates=100, behavior_updates=60, imagination_starts=256,
                   replay_steps=40_000, route_length=60.0, batch_windows=10),
}


def get_budget(name: str) -> Budget:
    from rider_bench.errors import UserError

    if name not in BUDGETS:
        raise UserError(f"unknown budget '{name}' (known: {', '.join(BUDGETS)})")
    return BUDGETS[name]
