//! The paper this project implements, equation by equation, with the item that implements
//! each: "Coordinating the motion of mobile robots using Cellular Neural Network". The crates'
//! documentation cites it as "the paper's eq. N".
//!
//! # §2 Cellular neural networks
//!
//! - **Eq. 1**, the continuous-time CNN:
//!   `dx_ij/dt = −x_ij + Σ_kl a_kl f(x_kl) + Σ_kl b_kl f(u_kl) + I`, f the linear saturation.
//!   [`crate::Network`] (any number of layers, built with [`crate::NetworkBuilder`] or
//!   [`crate::ChuaYang::network`]) integrated by [`crate::Continuous`] with Euler, RK4 or
//!   Dormand–Prince ([`crate::Integrator`]); f is [`crate::Output::Saturation`]. Templates
//!   are correlations ([`crate::CloningTemplate`], space-variant ones too), and nonlinear
//!   interactions extend the sums ([`crate::Interaction`]).
//! - **Eq. 2**, the discrete-time CNN: `x_ij(t + 1) = Σ a_kl f(x_kl(t)) + Σ b_kl f(u_kl) + I`.
//!   [`crate::Discrete`], or any [`crate::LocalRule`] on [`crate::Synchronous`].
//!
//! # §3 Path planning for one robot
//!
//! - **Eq. 3**, the weights: `a_kl = dist(p_ij, p_kl)`, the distance between the areas.
//!   [`crate::templates::DistanceTemplate`] over Moore or von Neumann neighbourhoods, with
//!   Euclidean, Manhattan, Chebyshev or octile distances between `w × h` areas
//!   ([`crate::templates::Metric`], [`crate::templates::CellSize`]).
//! - **Eq. 4**, the initial state: `x(0) = G ≫ 0` at the goal, 0 elsewhere.
//!   [`crate::planning::Diffusion::solve_goal`] (G from [`crate::planning::Diffusion::with_g`]).
//! - **Eq. 5**, the input: `u = 1` on a free cell, 0 on an obstacle.
//!   [`crate::planning::Diffusion::free_gain`], from a [`crate::planning::GridMap`].
//! - **Eq. 6**, the diffusion: `x_ij(t + 1) = u_ij · max_kl (x_kl(t) − a_kl)`, the goal held
//!   at G. A (max, +) template ([`crate::MaxPlus`]) in [`crate::MaxPlusRule`]: gain u, the
//!   goal a held cell.
//! - **Eq. 7**, stability: `x(t) = x(t + 1)` everywhere. [`crate::Stop`] with tolerance 0; the
//!   exact ordered schedule [`crate::Ordered`] reaches the same fixed point directly (or
//!   only at the cells asked for, [`crate::Ordered::fixed_point_at`], as
//!   [`crate::planning::GoalDistances`] reads path lengths), and
//!   [`crate::verify::diffusion_bound`] bounds the synchronous steps it takes. The robot
//!   moves to the neighbour of largest value: [`crate::planning::Diffusion::best_move`].
//!
//! # §4 A team of robots
//!
//! - **Eq. 8**, the second input: `v = G` at the goal, 0 elsewhere; **eq. 9**, the input with
//!   robots: `u = −1` on a cell a robot occupies; **eq. 10**, the diffusion with both:
//!   `x_ij(t + 1) = u_ij · max(v_ij, max_kl (|x_kl(t)| − a_kl))`. The floor v and the gain u
//!   of [`crate::MaxPlusRule`] with [`crate::Output::Abs`] as the output the neighbours read;
//!   [`crate::planning::Inputs`] and [`crate::planning::Occupancy`] set them cell by cell;
//!   [`crate::planning::CommonGoal`] is the behaviour.
//! - **Eq. 11**, a swarm: `v = G` on the cell behind the leader; **eq. 12**, `u = 0` ahead of
//!   the leader. [`crate::planning::Swarm`].
//! - **Eq. 13**, a moving goal: `v = G` on the cells within r of the goal; **eq. 14**, robots
//!   count as obstacles (`u = 0`). [`crate::planning::Surround`] with
//!   [`crate::planning::GoalMotion`].
//!
//! # §5 Moving in formation
//!
//! - **Eq. 15**, `v = G − ε·dist_ij` on the formation's cells S around the leader, and
//!   **eq. 16**, the constraint `ε·dist_ij ≪ a_kl` that keeps the slots' order below one
//!   step. [`crate::planning::InFormation`] over a [`crate::planning::Formation`] (chain,
//!   triangle, diamond, line), [`crate::planning::check_epsilon`] for eq. 16; a slot that
//!   falls on an obstacle, off the map or out of the leader's sight moves to the nearest cell
//!   that can hold it, or is dropped when none within 16 cells can; the report says which
//!   ([`crate::planning::SlotProblem`], [`crate::planning::SlotReport`]).
//!
//! Beyond the paper: multi-agent path finding on the same fields ([`crate::planning::mapf`]),
//! the classic image-processing templates and the CANDY file format
//! ([`crate::templates::Recipe`], [`crate::templates::TemFile`]), and cellular automata
//! ([`crate::templates::LifeLike`], [`crate::BitLife`]).
