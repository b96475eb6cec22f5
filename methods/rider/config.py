"""RIDER's hyper-parameters and training budgets, in one documented place.

`RiderConfig` fixes the networks and the losses: it is saved inside every checkpoint, so a
planner always rebuilds the exact networks it was trained with. `Budget` fixes how much
data is collected and how many updates are made; "quick" is for tests (well under 2 minutes),
"full" is the whole training from nothing, within 2 hours on the 2-core machine: rounds bounded
by wall-clock minutes, a final behaviour fit and the final-candidate stage.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from rider_bench.errors import UserError
from rider_bench.sim.route import RouteTracker
from rider_bench.suggest import unknown

CHECKPOINT_FORMAT = 2  # bump when the saved layout or the network shapes change incompatibly


ACTOR_GRADIENTS = ("dynamics", "reinforce")
SWEPT_MAPS = ("bearing", "points", "sweeps")
GRID_STEPS = ("off", "beside", "instead")
# Fields added after the shipped checkpoint was saved, with the value a checkpoint without them
# is read with (the networks it was trained as); at that value they stay out of a trial's key.
ADDED_FIELDS = {"grid_coordinates": False, "grid_sector_distances": False, "grid_local_clearance": False,
                "clearance_contact_margin": 0.0, "arc_danger_time": 0.0,
                "continuation_head_in_rehearsal": True, "actor_mirror_weight": 0.0,
                "swept_contact_margin": 0.0, "ttc_band_balanced": False, "swept_map": "bearing",
                "sweep_head": False, "rendered_frames": 0, "rendered_pretrain_updates": 0,
                "rendered_batch": 64, "rendered_weight": 1.0, "grid_steps": "off",
                "route_ahead_m": 0.0}
# Older still: before `dynamics_residual` D_v predicted z' itself.
LEGACY_FIELDS = {"dynamics_residual": False, **ADDED_FIELDS}
# Fields that fix the networks' shapes or what their outputs mean: a checkpoint keeps its own.
SHAPE_FIELDS = ("latent_dim", "min_std", "max_std", "image_channels", "elevation_channels", "embed_dim",
                "state_hidden", "depth_range", "elevation_scale", "gru_hidden", "head_hidden",
                "clearance_cap", "failure_horizon", "ttc_cap", "actor_hidden", "critic_hidden", "max_speed",
                "max_omega", "reverse_fraction", "model_hz", "goal_feature_range", "dynamics_residual",
                *ADDED_FIELDS)


@dataclass(frozen=True)
class RiderConfig:
    # The defaults are the shipped checkpoint's design (the sweep-map design of 20 Dec with gamma
    # 0.99; `--budget full --seed 1`, session 25, which adds the rendered frames: Budget.settings);
    # the arc-danger design it replaced (17 Dec) is `--set continuation_head_in_rehearsal=true
    # --set sweep_head=false --set swept_map=bearing --set swept_contact_margin=0.0
    # --set d_min_body=1.5 --set ttc_band_balanced=false --set gamma=0.97` (docs/rider.md).
    # --- latent space (T_u and D_v) ---
    latent_dim: int = 32  # q, size of the traversability representation z
    min_std: float = 0.1  # floor on the std of every latent Gaussian (keeps KL finite)
    max_std: float = 0.5  # ceiling; at 1.0 the shipped run's posterior std sat near it in 27 of 32 dims
    image_channels: int = 8  # width of the first camera conv (then 2x, 2x); 16 doubled the update cost
    elevation_channels: int = 16  # width of the first elevation conv
    # The elevation grid with each cell's x, y and distance to the footprint as three more input
    # channels (encoder.footprint_coordinates). Measured on a supervised proxy of T_u
    # (benchmarks/rider_encoder_generalisation.py, docs/rider.md "Close range"): see there.
    grid_coordinates: bool = False
    # Per sector, the footprint distance of the nearest tall known cell of the elevation grid,
    # beside T_u's learned features (encoder.grid_sector_distances); measured as above.
    grid_sector_distances: bool = False
    # 8 such read-outs from a learned, position-equivariant cell scorer with its own loss on
    # the clearance labels (encoder.LocalClearance). On the proxy, urban eval frames: front
    # clearance R^2 0.92 (0.83-0.85 without); obstacles within 0.3 m that the camera does not
    # see read 1 m or more too far in 10 % of frames (33 % without). A world-model update costs
    # about 2.6-3x as much (docs/rider.md, "Close range").
    grid_local_clearance: bool = True
    # A step channel in the grid (encoder.step_heights): the urban model read the first marsh
    # trench's lip as 3.1 m clear in heights, 1.8 m in steps (benchmarks/rider_step_input_probe.py;
    # docs/rider.md, "the first marsh trench"). "beside": height, known, steps; "instead": steps,
    # known (in the heights' place, so grid_sector_distances reads steps as heights).
    grid_steps: str = "off"
    embed_dim: int = 192  # encoder's fused feature size before the Gaussian
    state_hidden: int = 64  # MLP width over RobotState.vector()
    depth_range: float = 10.0  # metres (the camera's range); depth is divided by this and clipped to [0, 1]
    elevation_scale: float = 1.0  # metres; elevation is divided by this and clipped to [-2, 2]
    gru_hidden: int = 128  # D_v's GRU width
    # D_v predicts the change of z (z' = z + delta) rather than z' itself. Measured on the 16 Dec
    # run (docs/rider.md): with z' predicted from scratch, one open-loop step already lost 42 % of
    # the clearance variance the posterior latent carried; a 0.13-s step changes the scene little.
    dynamics_residual: bool = True
    head_hidden: int = 128  # width of the prediction heads
    # --- loss (1): KL(T_u || D_v) over windows of L steps ---
    window: int = 16  # L, steps per training window (2.1 s at 7.5 Hz)
    kl_weight: float = 0.1  # scale of the KL terms against the head losses (they are small numbers)
    kl_warmup: int = 200  # world-model updates over which the KL weight ramps from 0 to kl_weight
    free_nats: float = 1.0  # free bits: KL below this (per step, summed over z) is not penalised
    # The KL trains D_v only (T_u's side and D_v's inputs detached; see losses.world_model_losses)
    overshoot_weight: float = 0.5  # weight of the open-loop (multi-step) KL, eq. (1) as written; it
    # trains D_v only (T_u's side is detached): on T_u it penalised whatever a window's later
    # frames saw that its first did not, which is exactly a newly seen obstacle
    open_loop_head_weight: float = 0.5  # heads also fit on D_v's open-loop latents k = 1..L-1 steps
    # from a window's first frame, against the true labels at k: where rehearsals read them
    entropy_weight: float = 1e-4  # the "- E[entropy(T_u)]" term of eq. (1), kept small (Adam turns a
    # steady small gradient on the std into full-size steps: 1e-3 widened z until noise drowned it)
    # head loss scales (additions to the paper: targets that reach the encoder)
    motion_weight: float = 1.0
    clearance_weight: float = 1.0
    obstacle_weight: float = 1.0
    continuation_weight: float = 1.0
    speed_weight: float = 0.5
    ttc_weight: float = 1.0
    continuation_pos_weight: float = 5.0  # failures are rarer than successes; weight them in the BCE
    clearance_cap: float = 5.0  # metres; footprint sweep per sector beyond this is "free"
    failure_horizon: int = 6  # continuation label: "no contact within the next N model steps" (0.8 s)
    ttc_cap: float = 3.0  # seconds; time-to-collision label along the commanded arc is capped here
    # Each recorded frame also gets the time to collision of this many random commands (uniform
    # over the normalised action box), from the true obstacles at its pose. Why: the data hold
    # only the commands the collection policies chose, and a TTC head fitted on those alone,
    # asked about 29 other arcs, scored R^2 -2.2 (docs/rider.md, "three tries at its foresight").
    ttc_probes: int = 4
    # The TTC loss as the mean over true-TTC bands of each band's squared error (losses.
    # band_balanced_mse) instead of plain MSE. Why: with 88 % of commands at the 3-s cap the head
    # regressed to it (true < 0.25 s read 0.88 s); refitted band-balanced on the arc-danger run's
    # frozen latents it read 0.33 s there, 2.82 s at the cap (benchmarks/rider_ttc_refit.py).
    ttc_band_balanced: bool = True
    d_min_body: float = 0.75  # metres from the body's footprint: r_obs counts obstacles nearer than this
    # (the paper's d_min is not given; rider_bench.rewards.D_MIN = 2 m from the centre is 1.25 m from
    # the bumper but 0.6 m from a side). 20 Dec: at 1.5 m, turning past a parked car cost more r_obs
    # than standing beside it; with the obstacle head refitted at 0.75 m an actor passed the car
    # (docs/rider.md, "what a start map can say"); the sweep-map runs of 20 Dec used 0.75 m
    # --- emulated rehearsals, eq. (3) ---
    horizon: int = 15  # H, imagined steps (2 s at 7.5 Hz)
    gamma: float = 0.99  # 100 model steps (13 s) weigh in a return, longer than the 10 s without
    # progress that end a trial as stuck. 21 Dec, session 25: at 0.97 (4.4 s) the rendered design's
    # rounds' actors validated at 9 and 7 of 24, at 0.99 at 18 of 24 with no collision
    # (docs/rider.md, "Measured: gamma 0.99")
    lam: float = 0.95  # lambda-return mixing
    actor_entropy: float = 3e-4  # weight of the action-entropy bonus (DreamerV3's, with returns
    # normalised). Measured on the 85-min world model, a fresh actor after 200 updates at the final
    # weights: at 3e-3 its pre-tanh speed std grew to 0.8-1.05 and its mean policy scored 0.34 in
    # its own model; at 3e-4, std 0.14 and 0.86 (holding full speed: -0.38). The 85-min actor had
    # std 1.5 (the ceiling) around a mean of -2: its samples moved, its mean (what runs) did not
    # How the actor's gradient is estimated. "reinforce" is eq. (3) as written: score function
    # ln p(a) times the advantage over the critic. "dynamics" backpropagates the lambda-return
    # through D_v, the heads and the reparameterised action (DreamerV1's estimator for continuous
    # actions); measured on the 28-min checkpoint of the REINFORCE run, its actor scored -0.47 in
    # its own model where a constant full-speed command scored +5.3.
    actor_gradient: str = "dynamics"
    actor_mean_penalty: float = 1e-3  # weight on the squared pre-tanh action mean: keeps the actor out
    # of tanh's flat tails. Measured: the first-stage actor learned to stop with a pre-tanh speed
    # mean of -12.5 (median over 851 frames), where tanh's gradient is ~1e-10, and stayed stopped
    # in the last stage although its own model scored full speed 3.5 higher than its policy
    # weight of the actor's mirror asymmetry (behavior.mirror_asymmetry) on the imagination starts;
    # 0 = off. Why: every run's actor turned left with the waypoint straight ahead (+0.86 and
    # +1.26 rad/s, 81-95 % of frames) although its own model rates driving straight best there
    # (imagined return 8.3 against 3.9 for a 1 rad/s left turn at 1.5 m/s); it drifted left of
    # the route and stopped facing roadside obstacles (docs/rider.md, "The left bias").
    actor_mirror_weight: float = 0.0
    actor_hidden: int = 128
    critic_hidden: int = 128
    critic_ema: float = 0.02  # target critic update rate
    fail_penalty: float = 30.0  # reward at a predicted failure when fail_penalty_horizons is 0
    # (addition: the paper ends the episode; the 13 Dec run's 3.0 cost 2.5 steps of progress, and
    # its model ranked driving on into a car above braking)
    # metres; 0 = off. In rehearsals an imagined front clearance (the clearance head's nearest of
    # the three front sectors) under this margin also counts as a contact, from 0 at the margin to
    # 1 at 0 m, beside the continuation head. Why: the continuation label ("contact within N
    # steps") is learned under the collection policies, which mostly brake or swerve near an
    # obstacle, so at 0.3-1 m ahead and over 1 m/s it reads P(contact) 0.12 on the replay (label
    # 0.15), and the 17 Dec actor drove into a tree at 2-3 m/s with P(fail) <= 0.01 while its
    # clearance head read 1.5 -> 0.8 m (docs/rider.md, "The cell-scorer run")
    clearance_contact_margin: float = 0.0
    # seconds; 0 = off. In rehearsals a command whose predicted time to collision along its own
    # arc (the TTC head on (z, a), fitted on the probe commands above) is under this also counts
    # as a contact, from 0 at this time to 1 at 0 s, beside the continuation head. Why: the
    # continuation head reads z alone, so it can only say what the collection policies usually
    # did next (they braked), not what this command leads to (docs/rider.md, "Arc danger").
    # 0.8 s = failure_horizon model steps, the continuation label's own window.
    arc_danger_time: float = 0.8
    # Whether rehearsals read the continuation head (z alone) as P(no contact) beside the arc
    # danger. Off: the arc danger alone says whether a step fails. Why: the head's label is what
    # the collection policies did next, so where they often hit something (near-miss runs at lamp
    # posts) it fails every command alike; the 17 Dec arc-danger actor stood 2.5 m short of a lamp
    # post 1.5 m beside the route, the head's failure term -10.5 at 1.5 m/s over 2 s against 1.6-2.5
    # of progress, while the TTC head read every command free (docs/rider.md).
    continuation_head_in_rehearsal: bool = False
    # metres; 0 = off. In rehearsals the start frame's clearance head is read as a map: once the
    # imagined travel from the start comes within this margin of its sector's free distance, the
    # step counts as a contact (`rehearsal.SweptClearance`), beside the arc danger. Why: the
    # clearance head reads close obstacles well (front R^2 0.88 on eval; 0.66 / 0.40 / 0.45 m
    # against true 0.76 / 0.55 / 0.33 m before the traced tree) while the TTC head read 2.0-2.5 s
    # against a true 0.1-0.3 s there, and D_v's later latents forget what the start frame saw.
    swept_contact_margin: float = 0.25
    # How rehearsals read that map. "bearing": the sector of the travel's bearing from the start,
    # its free distance against the distance travelled. "points": the leading edges of the stopped
    # footprint sweeps, less what another sweep proves free (methods/rider/free_space.py); the
    # imagined footprint reaching one is the contact. Why: with "bearing" every way past a car 1.4 m
    # ahead read as contact (a left turn's travel keeps a forward bearing for a metre) and the
    # 17 Dec actor stood there; docs/rider.md ("what a start map can say") measures all three.
    # "sweeps": the same points from the sweep head's 24 per-direction clearances (needs
    # `sweep_head`); each sector's one value stands for three sweeps, and the points map puts
    # phantom obstacles where the two sweeps it did not stop on were free (with the true labels
    # near obstacles: 32 % of free commands stopped from 8 sectors, 19 % from 24 sweeps;
    # benchmarks/rider_map_oracle.py).
    swept_map: str = "sweeps"
    # A head on z for the 24 footprint sweeps (every 15 degrees; sim.danger.sweep_clearance), the
    # labels the 8 sectors are minima of; read only by `swept_map = "sweeps"`.
    sweep_head: bool = True
    # Frames cast without physics (rendered.py): approaches to obstacles across the train map, the
    # close range the physics episodes rarely reach. T_u and the frame-reading heads are fitted on
    # `rendered_pretrain_updates` batches of them before the rounds, and on `rendered_batch` of
    # them beside every world-model batch after (weight `rendered_weight`). 0 frames: off, as the
    # shipped checkpoint was trained (issue 13 asks for 100k; 4.4 ms a frame on one core,
    # benchmarks/rider_rendered_frames.py).
    rendered_frames: int = 0
    rendered_pretrain_updates: int = 0
    rendered_batch: int = 64
    rendered_weight: float = 1.0
    fail_penalty_horizons: float = 1.5  # a predicted failure costs this many horizons of full-speed
    # progress at the current lambda_1 (1.5 x 0.4 x 3 m/s x 15 steps = 27 in the last stage, 6.75 in
    # the first). A fixed 30 against lambda_1 = 0.1 (progress 0.3 a step) made the first stage's
    # actor stand still: 76 of its first 95 episodes ended "stuck"
    # r_goal counted in metres per second of progress (d^{t-1} - d^t times model_hz). The paper
    # gives no step length; per 7.5 Hz step, full speed earned 0.4 m x lambda_1 = 0.04 against up
    # to 0.7 for alignment and -1/d per obstacle within d_min, and the 60-min actor stood still.
    goal_reward_per_second: bool = True
    # metres; imagined progress stops counting inside it: the harness's own switching distance, so
    # imagination and execution move on at the same place. At 2 m (before 16 Dec, night) every plan
    # earned zero progress within 2 m of a waypoint the harness had not yet passed, and rider-select
    # stood still there (urban eval 15.9 m, 1.2 m before the waypoint at 17 m; docs/rider.md)
    waypoint_radius: float = RouteTracker.REACHED
    # Metres the training rehearsals assume the route goes on past the goal waypoint, straight on
    # the line from the rehearsal's start through it (rehearsal.route_ahead, pass_waypoint); 0: the
    # route ends at the waypoint (every checkpoint before session 30). There, passing a waypoint
    # loses progress, alignment and the critic's value, though the harness hands over the next
    # waypoint: the actor learns to arrive and stop, and of the stuck endings of two validation
    # stores 12 of 44 lay within 1 m of a waypoint, 9 of them just after passing it
    # (docs/rider.md, "Measured: planning with the steps model"). rider-select and rider-shield
    # use 10 m at execution whatever this says (selection.ROUTE_AHEAD_M).
    route_ahead_m: float = 0.0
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
        if self.swept_map not in SWEPT_MAPS:
            raise ValueError(f"swept_map must be one of {', '.join(SWEPT_MAPS)}, got {self.swept_map!r}")
        if self.grid_steps not in GRID_STEPS:
            raise ValueError(f"grid_steps must be one of {', '.join(GRID_STEPS)}, got {self.grid_steps!r}")
        if self.route_ahead_m < 0:
            raise ValueError(f"route_ahead_m must be >= 0 metres, got {self.route_ahead_m}")
        if self.swept_map == "sweeps" and not self.sweep_head:
            raise ValueError("swept_map \"sweeps\" reads the sweep head: set sweep_head too")

    def with_training_settings_of(self, current: RiderConfig) -> RiderConfig:
        """This checkpoint's network shapes with `current`'s training settings: a resumed run
        continues with the code's losses and rates (one resumes after a fix), on the same networks."""
        return RiderConfig(**{**current.to_dict(), **{k: getattr(self, k) for k in SHAPE_FIELDS}})

    def with_settings(self, settings: dict) -> RiderConfig:
        """This config with `settings` ({field: value}, `rider-bench train rider --set`) in place;
        an unknown field or a value of the wrong type is a one-line UserError."""
        defaults = self.to_dict()
        for key, value in settings.items():
            if key not in defaults:
                raise UserError(unknown("RIDER setting", key, sorted(defaults)))
            kind = type(defaults[key])
            if kind is float and type(value) is int:  # JSON's 1 for 1.0
                value = float(value)
            if type(value) is not kind:  # exact: a bool is not taken for an int
                raise UserError(f"RIDER setting {key} takes a {kind.__name__}, got {value!r}")
            defaults[key] = value
        try:
            return RiderConfig(**defaults)
        except ValueError as exc:
            raise UserError(f"RIDER settings: {exc}") from None

    def to_dict(self) -> dict:
        return asdict(self)

    def key_dict(self) -> dict:
        """What a trial's key records of this config: every field, except the fields added since
        a checkpoint was saved while they hold the value that checkpoint is read with (the same
        networks, so the same trials; the store keeps them)."""
        return {k: v for k, v in self.to_dict().items() if ADDED_FIELDS.get(k, object()) != v}

    @classmethod
    def from_dict(cls, data: dict) -> RiderConfig:
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in {**LEGACY_FIELDS, **data}.items() if k in known})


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
    route_length: float  # metres of each collection route (random route across the train section)
    batch_windows: int  # windows of L steps per world-model batch (and imagination starts / L)
    background_collection: bool = False  # collect in a second process on the other core
    min_frames: int = 0  # frames in the replay before the world model starts fitting
    behavior_start: int = 0  # world-model updates before behaviour learning starts (a model that
    # cannot yet see obstacles teaches the actor to drive into them: half the shipped run's compute)
    actor_ready: int = 0  # behaviour updates before the actor drives collection episodes
    final_dynamics_updates: int = 0  # after the last round: D_v refitted this many times on T_u's frozen
    # latents of the whole replay (residual; methods/rider/dynamics_refit.py), before the final fit
    final_behavior_updates: int = 0  # after the last round: B_w fitted this many more times in
    # rehearsals of the final world model, frozen, at the final weights (step 2 of the paper's
    # two-step optimisation, once more against the model that ships; docs/rider.md)
    behavior_members: int = 0  # after the final fit: B_w as this many members, each the final actor
    # and critic fitted final_behavior_updates more times with its own seed; `rider` drives the mean
    # of their mean commands (trainer._behavior_members says why); 0 or 1: one actor
    final_candidates: int = 0  # after the final fit (before any members): this many actors, the final
    # actor and refits of it (with rounds_candidate, the rounds' actor first), each driven on validation
    # trials on the training section's worlds; the one with the most goals is kept
    # (methods/rider/validation.py says why); 0 or 1: no choice
    rounds_candidate: bool = False  # candidate 0 is the rounds' actor (before the final fit), then the
    # final actor and its refits: on session 23's run the rounds' actor validated at 9 of 24, the
    # final fit's at 6 (docs/rider.md, "Measured: a full run with rendered frames")
    validation_variants: int = 1  # the section's first K worlds (0: its own route; then generated)
    validation_trials: int = 1  # trial seeds on each of them
    validation_seconds: float | None = None  # simulated limit of a validation trial (None: the
    # benchmark's, 60 s + route length / 0.5 m/s)
    scratch_gb: float = 0.0  # what a run writes beside its checkpoint (episodes, rendered frames),
    # checked against the free disk before it starts (disk_space.py)
    settings: tuple[tuple[str, object], ...] = ()  # RiderConfig fields a fresh run of this budget
    # sets (`--set` overrides them; a resumed run keeps its checkpoint's shape fields)


BUDGETS: dict[str, Budget] = {
    "quick": Budget(name="quick", rounds=2, max_minutes=1.5, episodes_per_round=2, episode_seconds=6.0,
                    seed_rounds=1, model_updates=8, behavior_updates=6, imagination_starts=64,
                    replay_steps=2_000, route_length=25.0, batch_windows=4, final_dynamics_updates=10,
                    final_behavior_updates=6, behavior_members=2, final_candidates=2,
                    validation_seconds=6.0),
    # 76 min of rounds, about 3 of the final fit and about 26 of the candidate stage: at most 2 h
    # from nothing, one command (issue 13). Until 21 Dec, session 22, "full" was 110 min of rounds
    # and the stage a budget of its own ("validated"), 148 min in all (docs/rider.md, "Budgets").
    "full": Budget(name="full", rounds=100_000, max_minutes=76.0, episodes_per_round=0, episode_seconds=25.0,
                   seed_rounds=0, model_updates=40, behavior_updates=20, imagination_starts=256,
                   replay_steps=200_000, route_length=50.0, batch_windows=8, background_collection=True,
                   min_frames=3_000, behavior_start=1_200, actor_ready=200,
                   # 0: the refit halves D_v's open-loop clearance error but did not drive better on
                   # the train route (docs/rider.md, "D_v refit"); kept as an option, tested by quick.
                   # members 0 (one actor): four refits' mean finished the urban eval route 5 of 5, the
                   # trainer's own four members 0 of 5 (docs/rider.md, "Measured: B_w as four members")
                   final_dynamics_updates=0, final_behavior_updates=300, behavior_members=0,
                   # B_w's actor picked among 3 candidates (the rounds' actor, the final actor, one
                   # refit) on the train section's first 12 worlds x 2 trial seeds: 72 trials, as the
                   # 6 x 12 stage until session 24, which could not separate 3 from 3 of 12 where 24
                   # trials said 9 against 6 (validation.py; docs/rider.md, "Measured: the final
                   # actor picked" and "a full run with rendered frames")
                   final_candidates=3, rounds_candidate=True, validation_variants=12,
                   validation_trials=2, scratch_gb=10.0,  # 9 GB measured (disk_space.py)
                   # 100,000 frames cast without physics, 500 pretraining batches: the model meets
                   # its three targets in both draws of sessions 23-24, and with gamma 0.99 the
                   # run's actor validated at 18 of 24 (docs/rider.md, "Rendered frames", "gamma")
                   settings=(("rendered_frames", 100_000), ("rendered_pretrain_updates", 500))),
}


def get_budget(name: str) -> Budget:
    from rider_bench.errors import UserError

    if name not in BUDGETS:
        raise UserError(f"unknown budget '{name}' (known: {', '.join(BUDGETS)})")
    return BUDGETS[name]
