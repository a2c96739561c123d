"""Quick try: the shipped agent on validation long routes with the cost shield at budget B."""
import json, sys, time
import torch as th
th.set_num_threads(1)
from sb3_dsach.workflow.models import load_model
from sb3_dsach.workflow.cost_shield import CostShield
from sb3_dsach.workflow.evaluation.runner import evaluate_policy_scenarios
from sb3_dsach.workflow.evaluation.scenarios import evaluation_config, held_out_seeds
model_path, budget, n, long_route, out = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), sys.argv[4] == "long", sys.argv[5]
model = load_model(model_path)
agent = CostShield(model, budget) if budget >= 0 else model
t = time.time()
res = evaluate_policy_scenarios(agent, seeds=held_out_seeds(n, 11000000), env_config=evaluation_config(long_route), progress=True)
m = {k: res.metrics[k] for k in ("arrival_rate", "collision_rate", "timeout_rate", "km_driven", "collisions_per_1000km", "mean_speed") if k in res.metrics}
if budget >= 0:
    m.update(threshold=agent.threshold, intervention_share=agent.interventions / max(agent.steps, 1))
m.update(budget=budget, episodes=n, long_route=long_route, wall_s=time.time() - t, model=model_path)
print(json.dumps(m))
json.dump(m, open(out, "w"), indent=1)
