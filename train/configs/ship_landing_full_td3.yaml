# ship_landing/full with TD3, no demonstrations: rocket/gimbal_3d's TD3 recipe on the 6-DoF
# landing through the body-rate loop, airwake and gusts on. reward=potential at discount 1 with
# a cost of 0.001 per 0.1 s step and graded crashes (a touchdown just outside the landing limits
# gives back 0.75 of the crash's -1); actions held 0.1 s; Gaussian noise 0.3 annealed to 0.05
# over 250k frames; inputs normalised from random-action statistics, the deck's spreads raised
# to those of real landings (Domain.input_spreads). gamma 0.995: a horizon of 200 steps, 20 s,
# past a sea state 6 wave period (12.4 s), where the PID waits 17 s on average for the deck.
# The card: seeds 1074741824 / 1075741824 / 1073741824, 2M frames in 63-67 min each (two runs
# at once, Zen 3), best policies 83 / 77 / 62 % of the card's 100 episodes (mean 74 %, sd 11 %),
# the first shipped; 90 % not reached (the history below, oldest first, ran at a cost of 0.002
# unless it says otherwise; the card before this one was 0.002's three seeds: 74 / 73 / 68 %).
# With gamma 0.99 and 0.005 a step (10 s), waiting for the deck was worth less than a quick
# touchdown that a graded crash makes cheap: a run with those (seed 1073741824, 2M frames, 51
# min, before the deck's spreads were declared) landed 65 % of the card's 100 episodes (seed
# 7), 95 % in calm seas and 5 % at sea state 6, and declaring the spreads alone left its
# evaluations where they were (25-65 % at 0.6-1M frames).
# These settings, same seed: evaluations 65-85 % from 1.25M frames (2M in 65 min, beside
# other runs); its best policy (1.83M frames) lands 77 % (68-84 %) of the card's episodes
# (PID 98 %, the DDPGfD card 69 %), still quickly (5.0 s) and crashing mostly at sea states
# 5-6. The same seed again after the input statistics came from one set of rollouts (2M frames
# across four sittings, 12k frames/min alone): evaluations 0 % to 625k frames, 20-65 % from
# 800k, 30-75 % over 1.6-2M; its best policy (1.9M frames) lands 75 % (66-83 %) of the card's
# episodes, touching down after 5.8 s. Not shipped: 90 % not reached.
# Waiting made cheaper instead (same seed, stopped at 1.0-1.1M frames): step_cost 0.0005 and
# crash_grading 0.25, at gamma 0.998 and at 0.995: evaluations 0-5 % throughout, their returns
# falling from -0.7 to -1.1 as the episodes lengthened (hovering, then crashing). The graded
# crash is what these runs learn to land from.
# Seeds 1074741824 and 1075741824 on a faster machine (2M frames in 44 min each, two runs at
# once): evaluations 0-5 % to 0.9M / 0.8M frames, then 35-85 % and 60-80 %; their best
# policies (1.78M / 1.70M frames) land 74 % (65-82 %) and 73 % (64-81 %) of the card's
# episodes. Seed 1073741824 rerun with them (the same code): 68 % (58-76 %). These three were
# ship_landing/full's card (mean 72 %, sd 3 %); 90 % is not reached: the crashes are
# touchdowns sliding over 0.5 m/s relative to the deck or with a foot off it (the policy lands
# 1.6 m from the centre on average, the PID 0.1 m), most at sea states 5-6.
# touchdown_shaping: 3 (drift, offset and tilt priced at the landing limits below 3 m),
# same seed: evaluations 45-75 % from 0.7M frames, best policy 66 % of the card's episodes:
# no better.
# Three more trials, none of them finished (two machine restarts ended them): actions held
# 0.04 s with gamma 0.998 and a cost of 0.0008 a step (the same horizon in steps of the
# deck's faster sampling): evaluations 0 % to 825k frames; touchdown_shaping 15 (the offset
# and drift priced through the whole descent): 0 % to 726k frames; the 0.002 card's shipped run
# (seed 1074741824) extended to 4M frames: evaluations 75-85 % over 3.0-3.45M frames, 20
# episodes each, ended before its best policy met the card's episodes.
# Waiting at half the price, step_cost 0.001 (crash grading 0.75 kept), the 0.002 card's seed
# 1074741824 on the Zen 3 machine (2M frames in 68 min beside other runs): evaluations 0-5 % to
# 1.0M frames, 35-60 % at 1.05-1.1M, 75-90 % over 1.8-2M; its best policy (training
# evaluations) lands 83 % (74-89 %) of the card's 100 episodes and its last 85 % (77-91 %),
# that card's policy 74 %; still 3-4 of 12 at sea state 6, 7-8 of 13 at 5. The same with crash
# grading 0.5 as well: 0-5 % to 540k frames, stopped there for another run.
# Seed 1075741824 at step_cost 0.001 (2M frames in 65 min, mostly alone): evaluations 0-10 % to
# 0.9M frames, 45-85 % from 1.0M; its best policy (1.58M frames) lands 77 % (68-84 %) of the
# card's episodes (that seed at 0.002: 73 %), its last 68 %. Two seeds at 0.001: 83 and 77 %,
# against 74 and 73 % at 0.002; still short of 90 %, 2 of 12 at sea state 6.
# Seed 1073741824 at 0.001 (2M frames in 63 min beside another run): evaluations 0-5 % to 1.0M
# frames, 15-65 % after; its best policy lands 62 % (at 0.002: 68 %). Released as the card: the
# three seeds' mean moved from 72 to 74 %, the shipped policy from 74 to 83 %.
# Stacks of observations (env.frame_stack=3: the last 0.3 s side by side, from which the deck's
# roll and pitch rates follow), seed 1074741824 at 0.001: evaluations 0-5 % to 1.57M frames,
# where the same seed unstacked was at 45-90 %; stopped there.
# The card's shipped run (seed 1074741824 at 0.001) continued to 4M frames (2M more in 60 min
# beside another run): evaluations 50-95 % (mean 75 %, 72 % over 3.5-4M, 70 % over 1.5-2M);
# its best policy by them (3.85M frames, 95 % on the eval seeds) lands 78 % (69-85 %) of the
# card's episodes and its last 72 %, where its 2M-frame best lands 83 %: touching down sooner
# (4.4-4.8 s) and missing more in calm seas. More frames are not what it lacks.
# Waiting cheaper still, step_cost 0.0005 with crash grading 0.75 (seed 1074741824, 1.5M
# frames in 50 min beside another run): evaluations 0-5 % to 1.4M frames, 25 % at most, its
# training episodes landing from about 1.2M frames, where at 0.001 they did from 0.9M; stopped
# at its 1.5M-frame budget here.
# A longer horizon, loss.gamma=0.998 (500 steps, 50 s; seed 1074741824, 2M frames in 77 min
# beside another run): evaluations 45-90 % from 1.0M frames, as at 0.995; its best policy
# lands 81 % (72-87 %) of the card's episodes and its last 63 %: softer (0.36 m/s) and later
# (7.2 s) touchdowns, 9 of 13 at sea state 5 and 5 of 12 at 6 (the card's: 7 and 3), but 2
# more misses in calm seas, all in winds of 3.5-6 m/s, touching down 2-3 m off the centre.
# The deck's roll and pitch rates added to the observation (the ship's angular velocity about
# x and y, in a trial build of the task that was not kept; same seed, 2M frames in 73 min
# beside another run): evaluations as without them; its best policy lands 80 % (71-87 %) of
# the card's episodes (7 of 13 at sea state 5, 4 of 12 at 6) and its last 66 %, waiting
# longer (9.5 s) and touching down softer (0.27 m/s). The rates are not what the policy lacks.
# Twice the updates per batch, optim.updates_per_batch=128 (same seed; 1.42M frames in 66 min,
# partly beside another run, stopped there): evaluations 20-55 % from 350k frames (at 64 the
# seed's began at 0.9M: 44k updates here, 56k there), then 20-65 % to 1.42M; its best policy
# so far (1.33M frames) lands 68 % (58-76 %) of the card's episodes.
algorithm: ddpg
env:
  task: ship_landing/full
  num_envs: 32
  task_kwargs: {reward: potential, discount: 1.0, step_cost: 0.001, crash_grading: 0.75}
  environment_kwargs: {control_timestep: 0.1}
collector:
  total_frames: 2000000
loss:
  gamma: 0.995
  td3: true
exploration:
  sigma: 0.3
  sigma_end: 0.05
  annealing_frames: 250000
network:
  input_scales: auto
eval:
  interval: 25000
logger:
  checkpoint_interval: 25000
