"""Typed configs. Defaults are the paper's Table 4; named configs (`paper`, `cpu`) are JSON overrides, and a
named config may carry per-dataset presets (a pattern of dataset names -> overrides) that apply before `--set`."""

import dataclasses
import enum
import fnmatch
import json
from importlib import resources

from mcplanner.data.registry import has_maze
from mcplanner.errors import UserError


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    horizon: int = 32  # H (Table 4)
    width: int = 64  # model width (Table 4)
    channel_mults: tuple = (1, 2, 4)
    kernel: int = 5  # (Table 4)
    emb_dim: int = 128
    prior_sigma: float = 0.05  # N(0, 0.05^2 I) perturbation of x1 = the latent code (Table 4)
    position_freqs: int = 0  # > 0: Fourier features of x_t's xy as extra network inputs (mazes; not in the paper)
    strides: tuple = (1, 4, 16)  # temporal strides of the training windows: dense and coarse levels, one model
    endpoint_input: bool = True  # start and goal enter the network and the prior's line (False: Diffuser's inpainting)
    goal_input: bool = False  # without endpoint_input: the network is told the goal, or that it has none (DD's CFG)
    inpaint_goal: bool = True  # without endpoint_input: the last keyframe's states are set to the goal
    state_only: bool = False  # the loss covers the states; actions come from the inverse-dynamics model (DD, DL, DV)


class Method(enum.StrEnum):
    """The trajectory model a run trains, on the shared data, backbone, critic and two-level decision."""

    MCPLANNER = 'mcplanner'  # the GCTM (Alg. 1) planned by Alg. 2
    DIFFUSER = 'diffuser'  # Diffuser: start and goal by inpainting, an iterative sampler (methods/diffuser.py)
    DD = 'dd'  # Decision Diffuser: states only, classifier-free guidance on the goal, inverse dynamics
    DIFFUSERLITE = 'diffuserlite'  # DiffuserLite: coarse-to-fine levels, few steps, many candidates by the critic
    DV = 'dv'  # Diffusion Veteran: one jumpy level, many candidates by the critic, inverse dynamics


class ConsistencyTarget(enum.StrEnum):
    ONLINE = 'online'  # G_sg(theta)(x_{t->u}, u, s): Eq. 11's stop-gradient copy of the trained parameters
    EMA = 'ema'  # G_EMA(x_{t->u}, u, s): Alg. 1, line 15 (the paper's two statements differ)


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    method: Method = Method.MCPLANNER  # set by `mcplanner train --method`, with METHOD_DEFAULTS
    steps: int = 1_000_000  # (Table 4)
    batch_size: int = 64  # (Table 4)
    lr_base: float = 0.0002  # lr = lr_base / (128 / batch_size) (Appendix B.1)
    ema: float = 0.999  # (Table 4)
    lambda_fm: float = 0.1
    lambda_ms: float = 1.0
    lambda_ctrl: float = 0.1
    coarse_grid: tuple = (1.0, 0.8, 0.6, 0.4, 0.2, 0.0)  # T_c (Table 4)
    sigma_min: float = 0.002
    sigma_max: float = 80.0
    rho: float = 7.0
    n0: int = 4  # N starts at 4 ...
    double_every: int = 100_000  # ... and doubles every 100k iterations (Table 4)
    n_max: int = 1024
    teacher_steps: int = 2  # at most this many Heun steps from t to u (the EMA teacher)
    target: ConsistencyTarget = ConsistencyTarget.ONLINE  # whose G jumps the teacher's x_u on to s
    goal_dropout: float = 0.0  # with model.goal_input: the goal is withheld from this fraction of windows (CFG)
    lambda_ode: float = 0.0  # > 0: G(x1, 1, 0) also pulled to the EMA's FM ODE solution from x1 (not in the paper)
    ode_steps: int = 16  # Heun steps of that solution (on the Karras grid)
    ode_subbatch: int = 8  # samples per batch for it (a uniform sub-batch)
    ot: bool = True  # conditional OT pairing (False: the "w/o OT" ablation)
    ot_epsilon: float = 0.01
    ot_iterations: int = 30
    use_ms: bool = True  # False: "w/o L_MS"
    use_ctrl: bool = True  # False: "w/o L_ctrl"
    ctrl_normalized: bool = False  # True: squared cosine of Jacobian column groups (scale-free), not Eq. 14's dots
    ms_subbatch: int = 16  # samples per batch for L_MS (unbiased: a uniform sub-batch and one random interval)
    ctrl_subbatch: int = 16  # samples per batch for L_ctrl (unbiased: a uniform sub-batch)
    split_at_jumps: bool = True  # windows never straddle a teleport in the data (data/jumps.split; not in paper)
    grad_clip: float = 1.0
    seed: int = 0
    log_every: int = 100
    val_every: int = 1000
    ckpt_every: int = 5000
    keep_checkpoints: int = 3


@dataclasses.dataclass(frozen=True)
class InverseConfig:
    """The inverse-dynamics model a_t = f(s_t, s_{t+g}, g) of the state-only methods (methods/inverse_dynamics.py),
    trained in its own phase; `max_gap` is the longest g: 1 for a stride-1 plan, the plan's stride for a jumpy one."""

    hidden: tuple = (256, 256)
    lr: float = 0.0003
    steps: int = 20000
    batch_size: int = 256
    max_gap: int = 1
    xy_target: bool = False  # True: f sees only s_{t+g}'s xy offset from s_t's (mazes), not its whole state


@dataclasses.dataclass(frozen=True)
class CriticConfig:
    enabled: bool = True
    hidden: tuple = (256, 256)
    position_freqs: int = 0  # > 0: Fourier features of obs's and goal's xy as extra inputs (mazes)
    discount: float = 0.99
    expectile: float = 0.9
    lr: float = 0.0003
    target_tau: float = 0.005
    steps: int = 0  # > 0: the critic's own phase before the GCTM's (training/critic_loop.py); 0: inside its update
    batch_size: int = 1024  # of the own phase (OGBench's GCIVL batch); alongside, the critic uses train.batch_size


class Endpoint(enum.StrEnum):
    CHAIN = 'chain'  # Alg. 2's chain: G(G(x1, 1, t_{K-1}), t_{K-1}, 0)
    JUMP = 'jump'  # G(x1, 1, 0): the same point for a consistent model, at half the sequential calls


class DenseValue(enum.StrEnum):
    HOPS = 'hops'  # the critic's feasibility of the plan's consecutive keyframes
    PROGRESS = 'progress'  # hops + V(tau_j, goal) where the executed part of the plan ends


class Execute(enum.StrEnum):
    ACTIONS = 'actions'  # the dense plan's own actions, in order, until the next decision
    INVERSE = 'inverse'  # every step, f(observed state, the plan's next keyframe, gap) of the inverse model


class Draw(enum.StrEnum):
    RANDOM = 'random'  # uniform over the data's rows
    COVER = 'cover'  # farthest-point sampling: spread evenly over the space the data visits


@dataclasses.dataclass(frozen=True)
class PlannerConfig:
    """Alg. 2 and its two levels in environment time (planners/mcplanner.py, planners/decision.py)."""

    num_candidates: int = 16  # N (Table 4)
    top_m: int = 4  # (Table 4)
    refine_steps: int = 2  # r (Table 4)
    refine_lr: float = 0.05  # step size on eps (in units of the latent's std)
    beta: float = 0.1  # weight of the critic's value in the score
    dense_value: DenseValue = DenseValue.HOPS  # the dense plan's critic term
    coarse_times: tuple = (0.8, 0.6, 0.4, 0.2, 0.0)  # K = 5 coarse queries t_k (Eq. 16)
    endpoint: Endpoint = Endpoint.CHAIN  # the plan that candidates are scored and refined on
    fine_per_interval: int = 2  # fine times per coarse interval (Eq. 17)
    warm_start: bool = True  # candidate 0 of each level reuses the previous decision's latent (not in the paper)
    replan_every: int = 8  # environment steps between decisions (a dense plan spans H - 1 = 31)
    action_gain: float = 1.0  # executed action = clip(gain * planned action) (planners/closed_loop.py says why)
    action_window: int = 1  # executed action k = the mean of the plan's actions k .. k + window - 1 (1: action k)
    sample_steps: int = 256  # denoising steps of an iterative baseline's sampler (Diffuser's maze setting)
    guidance: float = 1.0  # with model.goal_input: classifier-free guidance weight w (1: the conditional model alone)
    dense_stride: int = 1  # stride of the executed level (> 1: jumpy plans, executed through inverse dynamics)
    execute: Execute = Execute.ACTIONS  # what the closed loop executes (a state-only model: always INVERSE)
    track_ahead: int = 1  # with INVERSE: the plan's state this many steps ahead is the inverse model's target
    coarse_run: str = ''  # a second run's folder whose GCTM plans the coarse level (MCPlanner-2; '': this run's)


@dataclasses.dataclass(frozen=True)
class RoutingConfig:
    """Routing far goals through dataset states (planners/routing/); all off by default, as in the paper."""

    waypoints: int = 0  # W dataset states the coarse level may be routed through (0: no routing)
    draw: Draw = Draw.RANDOM  # how the W states are drawn (planners/routing/nodes.py)
    reach: int = 0  # steps beyond which the coarse level goes to a waypoint (0: the largest stride's span)
    edge: int = 0  # > 0: distances to the goal along a graph of waypoints joined within this many steps
    hop_pool: int = 128  # with the graph: a state's first hop is sought among its nearest waypoints (0: all W)
    calibrate_steps: bool = False  # critic steps -> real steps (routing/step_scale.py); edge and reach in real steps
    avoid_jumps: bool = False  # stay out of the data's teleporters whose exits vary (routing/hazards.py)
    jump_margin: float = 0.5  # position units kept clear around such a teleporter's disc (maze cells are 4 wide)
    line_of_sight: bool = False  # targets and graph hops in sight through the data's support (routing/sight.py)
    goal_slack: float = 0.0  # position units round a goal that the sight check leaves out (routing/sight.py)
    sight_margin: float = 0.0  # position units a segment in sight keeps from the support's edge (routing/sight.py)


@dataclasses.dataclass(frozen=True)
class EvalConfig:
    tasks: tuple = (1, 2, 3, 4, 5)
    episodes_per_task: int = 50  # OGBench protocol
    seed: int = 0


@dataclasses.dataclass(frozen=True)
class Config:
    name: str = 'paper'
    model: ModelConfig = ModelConfig()
    train: TrainConfig = TrainConfig()
    critic: CriticConfig = CriticConfig()
    inverse: InverseConfig = InverseConfig()
    planner: PlannerConfig = PlannerConfig()
    routing: RoutingConfig = RoutingConfig()
    eval: EvalConfig = EvalConfig()

    def to_dict(self):
        return dataclasses.asdict(self)


def executes_inverse(config):
    """Whether `config`'s closed loop executes the inverse-dynamics model's actions: always for a state-only model
    (its plans have no actions), and for any model with planner.execute 'inverse'. Such a run trains the inverse
    model in its own phase."""
    return config.model.state_only or config.planner.execute == Execute.INVERSE


# What the sampled baselines share: conditioned by inpainting (no line, a standard Gaussian prior), no latent
# refinement, fresh noise at every plan.
_SAMPLED = {
    'model.endpoint_input': False,
    'model.prior_sigma': 1.0,
    'planner.refine_steps': 0,
    'planner.warm_start': False,
}

# Each baseline's own choices, from its paper's maze settings, applied over the named config and its presets and
# under --set; a named config's "methods" section then names what the CPU reduces.
METHOD_DEFAULTS = {
    Method.MCPLANNER: {},
    # Diffuser: states and actions, one sample (no value-based selection), 256 steps.
    Method.DIFFUSER: {**_SAMPLED, 'planner.num_candidates': 1, 'planner.sample_steps': 256},
    # DD: the goal by classifier-free guidance (dropout 0.25, w 1.2), the start by inpainting, 200 steps.
    Method.DD: {
        **_SAMPLED,
        'model.goal_input': True,
        'model.inpaint_goal': False,
        'model.state_only': True,
        'train.goal_dropout': 0.25,
        'planner.guidance': 1.2,
        'planner.num_candidates': 1,
        'planner.sample_steps': 200,
    },
    # DiffuserLite: the decision's coarse-to-fine levels, 64 candidates per level picked by the critic, 3 steps.
    Method.DIFFUSERLITE: {
        **_SAMPLED,
        'model.state_only': True,
        'planner.num_candidates': 64,
        'planner.sample_steps': 3,
    },
    # DV: one jumpy level (32 keyframes x stride 16, its maze2d plan of 32 x 15 at the nearest trained stride),
    # 50 candidates picked by the critic, actions from inverse dynamics over the jump, 20 steps.
    Method.DV: {
        **_SAMPLED,
        'model.state_only': True,
        'planner.num_candidates': 50,
        'planner.sample_steps': 20,
        'planner.dense_stride': 16,
        'inverse.max_gap': 16,
        'routing.reach': 0,  # waypoints only beyond one jumpy window (0: the largest stride's span)
    },
}

NAMED = ('paper', 'cpu', 'tiny')
PLANNING = ('planner', 'routing')  # the sections a trained run may override at eval and plan time


def _coerce(current, value, key):
    if isinstance(current, enum.Enum):
        try:
            return type(current)(value)
        except ValueError as e:
            choices = ', '.join(m.value for m in type(current))
            raise UserError(f'{key} is one of {choices}, got {value!r}') from e
    if isinstance(current, bool):
        if isinstance(value, str):
            if value.lower() in ('1', 'true', 'yes'):
                return True
            if value.lower() in ('0', 'false', 'no'):
                return False
            raise UserError(f'{key} expects true or false, got {value!r}')
        return bool(value)
    if isinstance(current, tuple):
        if isinstance(value, str):
            value = json.loads(value) if value.startswith('[') else [v for v in value.split(',') if v]
        kind = type(current[0]) if current else float
        return tuple(kind(v) for v in value)
    try:
        return type(current)(value)
    except (TypeError, ValueError) as e:
        raise UserError(f'{key} expects a {type(current).__name__}, got {value!r}') from e


def apply_overrides(config, overrides):
    """overrides: {'train.steps': 100, ...}; unknown keys raise UserError listing the valid ones."""
    sections = {f.name: getattr(config, f.name) for f in dataclasses.fields(config) if f.name != 'name'}
    for key, value in overrides.items():
        section, _, field = key.partition('.')
        if section not in sections or field not in {f.name for f in dataclasses.fields(sections[section])}:
            valid = [f'{s}.{f.name}' for s, sec in sections.items() for f in dataclasses.fields(sec)]
            raise UserError(f'unknown config key {key!r}. Valid keys: {", ".join(valid)}')
        current = getattr(sections[section], field)
        value = _coerce(current, value, key)
        if key in POSITIVE and value < 1:
            raise UserError(f'{key} must be at least 1, got {value}')
        sections[section] = dataclasses.replace(sections[section], **{field: value})
    return dataclasses.replace(config, **sections)


POSITIVE = ('planner.replan_every', 'planner.track_ahead', 'planner.action_window')  # steps: 0 or less has no meaning

# The settings that read a state's first two dimensions as the agent's position in a maze (the locomaze families),
# with the value that turns each off. On a dataset without a maze (manipulation) they are off: `load` sets these
# values before --set, and check_dataset refuses a config that turns one back on.
MAZE_ONLY = {
    'model.position_freqs': 0,  # Fourier features of x_t's xy
    'critic.position_freqs': 0,  # the same for the critic's obs and goal
    'train.split_at_jumps': False,  # teleports found by xy displacement (data/jumps.py)
    'routing.avoid_jumps': False,  # teleporter discs in xy (planners/routing/hazards.py)
    'routing.line_of_sight': False,  # the occupancy grid of the data's xy (planners/routing/sight.py)
    'inverse.xy_target': False,  # the inverse model's target as an xy offset (methods/inverse_dynamics.py)
}


def _value(config, key):
    section, _, field = key.partition('.')
    return getattr(getattr(config, section), field)


def check_dataset(config, dataset):
    """UserError where `config` turns on a maze-only setting (MAZE_ONLY) for a dataset without a maze."""
    if has_maze(dataset):
        return
    on = [k for k, off in MAZE_ONLY.items() if _value(config, k) != off]
    if on:
        fix = ' '.join(f'--set {k}={str(MAZE_ONLY[k]).lower()}' for k in on)
        verb = 'reads' if len(on) == 1 else 'read'
        raise UserError(
            f'{", ".join(on)} {verb} the first two state dimensions as a position in a maze, and {dataset} has '
            f'no maze; turn {"it" if len(on) == 1 else "them"} off ({fix})'
        )


def _presets(data, dataset):
    """The overrides a named config's JSON `data` applies to `dataset` ("presets": pattern -> overrides, in order)."""
    out = {}
    for pattern, values in data.get('presets', {}).items():
        if fnmatch.fnmatch(dataset, pattern):
            out.update(values)
    return out


def _read(name):
    if name not in NAMED:
        raise UserError(f'unknown config {name!r}. Named configs: {", ".join(NAMED)}')
    return json.loads(resources.files(__package__).joinpath(f'{name}.json').read_text())


def method_overrides(data, method):
    """The overrides of `method` (a Method or its name): its METHOD_DEFAULTS, then the named config's reductions."""
    method = _coerce(Method.MCPLANNER, method, 'train.method')
    return {'train.method': method.value, **METHOD_DEFAULTS[method], **data.get('methods', {}).get(method.value, {})}


def load(name, overrides=None, dataset=None, method=Method.MCPLANNER):
    """A named config, with its presets for `dataset` (when given), then `method`'s overrides, then (a dataset
    without a maze) MAZE_ONLY's off values, then `overrides` ('section.field' -> value; a `train.method` there
    chooses the method, with its defaults)."""
    method = (overrides or {}).get('train.method', method)
    data = _read(name)
    flat = {k: v for k, v in data.items() if not k.startswith('_') and k not in ('presets', 'methods')}
    config = apply_overrides(Config(name=name), flat)
    if dataset is not None:
        config = apply_overrides(config, _presets(data, dataset))
    config = apply_overrides(config, method_overrides(data, method))
    if dataset is None:
        return apply_overrides(config, overrides or {})
    if not has_maze(dataset):
        config = apply_overrides(config, MAZE_ONLY)
    config = apply_overrides(config, overrides or {})
    check_dataset(config, dataset)
    return config


def planning_of(run_config, overrides=None, named=None, dataset=None):
    """The run's saved config with planning overrides applied: what a trained run plans with. Only planner.* and
    routing.* keys are accepted; training settings are fixed by the checkpoint. `named` (e.g. 'paper', the
    paper's Alg. 2 without routing) takes the planner and routing sections of that named config (with its presets
    for `dataset`, the run's) instead of the run's own, before the overrides."""
    if named is not None:  # that config's planning, with the run's method's own planner choices as it trained
        method = run_config.train.method
        base = load(named, dataset=dataset, method=method)
        data = _read(run_config.name) if run_config.name in NAMED else {}
        own = [k for k in method_overrides(data, method) if k.partition('.')[0] in PLANNING]
        kept = {k: getattr(getattr(run_config, k.partition('.')[0]), k.partition('.')[2]) for k in own}
        run_config = dataclasses.replace(run_config, planner=base.planner, routing=base.routing)
        run_config = apply_overrides(run_config, kept)
    fixed = sorted(k for k in overrides or {} if k.partition('.')[0] not in PLANNING)
    if fixed:
        raise UserError(
            f'only planner.* and routing.* overrides apply to a trained run, not {", ".join(fixed)}: training '
            'settings are fixed by the checkpoint (retrain with `mcplanner train --set ...` to change them)'
        )
    return apply_overrides(run_config, overrides or {})


# Run folders whose config predates the routing section hold its keys under planner.*.
ROUTING_KEYS = {
    'planner.waypoints': 'routing.waypoints',
    'planner.waypoint_draw': 'routing.draw',
    'planner.waypoint_reach': 'routing.reach',
    'planner.waypoint_edge': 'routing.edge',
    'planner.calibrate_steps': 'routing.calibrate_steps',
    'planner.avoid_jumps': 'routing.avoid_jumps',
    'planner.jump_margin': 'routing.jump_margin',
    'planner.line_of_sight': 'routing.line_of_sight',
}


def from_dict(d):
    """Rebuilds a Config saved with `to_dict` (checkpoints, run folders). Keys this version does not have are
    dropped; every current key not in `d` keeps its default."""
    known = {
        f'{f.name}.{g.name}' for f in dataclasses.fields(Config) if f.name != 'name' for g in dataclasses.fields(f.type)
    }
    flat = {f'{s}.{k}': v for s, sec in d.items() if isinstance(sec, dict) for k, v in sec.items()}
    flat = {ROUTING_KEYS.get(k, k): v for k, v in flat.items()}
    return apply_overrides(Config(name=d.get('name', 'paper')), {k: v for k, v in flat.items() if k in known})


def parse_overrides(items):
    """['train.steps=100', ...] -> {'train.steps': '100', ...}."""
    out = {}
    for item in items or []:
        key, sep, value = item.partition('=')
        if not sep:
            raise UserError(f'override {item!r} must look like section.key=value, e.g. train.steps=1000')
        out[key.strip()] = value.strip()
    return out
