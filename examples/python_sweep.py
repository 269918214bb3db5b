# %% [markdown]
# # v̄ and P̄ against frequency from Python
#
# A notebook-style script (cells marked `# %%`, as Jupyter, VS Code and jupytext read them):
# evaluate a grid of designs around Table 4 with the stickslip engine and plot it.
# Install the module first: `pip install ./python` (or `maturin develop -m python/Cargo.toml`).

# %%
import numpy as np
import stickslip

f = np.linspace(5e3, 20e3, 61)
curves = {V: stickslip.evaluate({"frequency": f, "amplitude": V}) for V in (40, 100, 160)}

# %% [markdown]
# Each result is a dict of arrays; a failed design has NaN figures and its reason in `error`.

# %%
r = curves[100]
best = np.nanargmax(r["mean_velocity"])
print(f"fastest at {f[best] / 1e3:.2f} kHz: {r['mean_velocity'][best] * 1e3:.4f} mm/s, "
      f"P̄ friction {r['mean_power'][best] * 1e3:.4f} mW, separated: {r['separated'][best]}")

# %%
import matplotlib.pyplot as plt

fig, (ax_v, ax_p) = plt.subplots(1, 2, figsize=(10, 4))
for V, r in curves.items():
    ax_v.plot(f / 1e3, r["mean_velocity"] * 1e3, label=f"{V} V")
    ax_p.plot(f / 1e3, r["mean_power"] * 1e3, label=f"{V} V")
ax_v.set(xlabel="frequency f (kHz)", ylabel="mean velocity v̄ (mm/s)")
ax_p.set(xlabel="frequency f (kHz)", ylabel="friction power P̄ (mW)")
ax_v.legend()
fig.tight_layout()
plt.show()

# %% [markdown]
# A study of your own, with a callback each generation (Ctrl-C stops it with KeyboardInterrupt):

# %%
result = stickslip.optimize(
    study={"constraints": ["min_normal_force >= 0.1 N", "mean_power <= 88 uW"],
           "select": "max mean_velocity"},
    population=40, generations=20, seed=1,
    callback=lambda g, s: print(g, s["hypervolume"]) if g % 5 == 0 else None,
)
print(result["selected"])
