"""Design exploration: vectorised PPO on the quadrotor, S seeds, periodic held-out eval."""
import argparse, json, time, math, sys
import numpy as np, torch
torch.set_num_threads(1)
from gymnasium.vector import AutoresetMode
from stlreward.envs import QuadrotorVectorEnv
from stlreward.envs.quadrotor_v0 import DEFAULT_MAX_EPISODE_STEPS, TaskOptions, worst_step_reward, DT
from stlreward.learners.ppo import PPOSettings, PPOTrainer
from stlreward.experiments import quadrotor as q
from stlreward.experiments import arms
from stlreward.shaping import EnvReward

p = argparse.ArgumentParser()
p.add_argument("--seeds", type=int, default=3)
p.add_argument("--steps", type=int, default=3_000_000)
p.add_argument("--every", type=int, default=500_000)
p.add_argument("--arm", default="vanilla")
p.add_argument("--set", action="append", default=[], help="dotted=json")
p.add_argument("--tag", default="x")
a = p.parse_args()

design = json.loads(json.dumps(q.LEARNING_DESIGN))
for s in a.set:
    k, v = s.split("=", 1)
    sec, key = k.split(".")
    design.setdefault(sec, {})[key] = json.loads(v)
design["arms"] = [a.arm]; design["seeds"] = 1
from stlreward.experiments.config import from_mapping
cfg = from_mapping(q.QuadrotorConfig, design, where="x")
L = cfg.learner
st = PPOSettings(learning_rate=L.learning_rate, n_envs=L.n_envs, n_steps=L.n_steps, batch_size=L.batch_size,
                 n_epochs=L.n_epochs, gamma=L.gamma, gae_lambda=L.gae_lambda, clip_range=L.clip_range,
                 ent_coef=L.ent_coef, vf_coef=L.vf_coef, max_grad_norm=L.max_grad_norm,
                 log_std_init=L.log_std_init, normalize_observations=L.normalize_observations, pi_arch=L.net_arch, vf_arch=L.net_arch)
S = a.seeds
env = q._vector_env(S * L.n_envs, cfg.env, L.gamma)
shaper = arms.make_shaper(a.arm, cfg.shaping, DT)
from stlreward.shaping.normalize import ReturnStdRewards
norm = ReturnStdRewards(S*L.n_envs, L.gamma) if L.normalize_rewards else None
tr = PPOTrainer(env, list(range(S)), shaper, st, q.SIGNALS, cfg.shaping.partial_length, normalize=norm)

class One:
    def __init__(s, k): s.k = k
    def predict(s, obs, deterministic=True):
        x = np.zeros((S, obs.shape[0], obs.shape[1]), np.float32); x[s.k] = obs
        return tr.act(x, deterministic=True)[s.k], None

t0 = time.perf_counter(); nxt = a.every
print(f"[{a.tag}] {design}", flush=True)
while tr.num_timesteps < a.steps:
    r = tr.collect_rollout(); tr.update(r)
    if tr.num_timesteps >= nxt or tr.num_timesteps >= a.steps:
        nxt += a.every
        el = time.perf_counter() - t0
        rows = []
        for k in range(S):
            m = q.evaluate(One(k), cfg.evaluation, cfg.env, L.gamma)
            rows.append({kk: float(np.nanmean(m[kk])) if np.isfinite(m[kk]).any() else float('nan') for kk in ("success","hold","crash","final_distance")})
        ep = [e.length for e in tr.episodes[-2000:]]
        ls = tr.policy.log_std.detach().mean().item()
        print(f"[{a.tag}] step {tr.num_timesteps} {el:.0f}s {S*tr.num_timesteps/el:.0f} sps eplen {np.mean(ep):.0f} logstd {ls:.2f} | "
              + " | ".join(f"s{r['success']:.2f} h{r['hold']:.2f} c{r['crash']:.2f} d{r['final_distance']:.3f}" for r in rows), flush=True)
