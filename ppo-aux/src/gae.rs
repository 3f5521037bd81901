//! Generalised advantage estimation (Eq. 6).

/// Advantages and returns of one actor's `T` steps.
///
/// - `values[t]`: `V(s_t)` under the rollout policy;
/// - `next_values[t]`: the value of the state after step `t`: `V(s_{t+1})` inside an
///   episode, `V(final observation)` where the episode was truncated, anything where it
///   terminated (it is not used), and for the last step the value of the observation the
///   next rollout starts from;
/// - `terminated[t]`: the episode reached a terminal state at step `t` (no bootstrap);
/// - `ended[t]`: the episode ended at step `t` (terminated or truncated): the recursion
///   does not cross it.
///
/// `delta_t = r_t + gamma (1 - terminated_t) V_next_t - V_t`,
/// `A_t = delta_t + gamma lambda (1 - ended_t) A_{t+1}`, returns `A_t + V_t`.
pub fn gae(
    rewards: &[f32],
    values: &[f32],
    next_values: &[f32],
    terminated: &[bool],
    ended: &[bool],
    gamma: f64,
    lambda: f64,
) -> (Vec<f32>, Vec<f32>) {
    let n = rewards.len();
    assert!(
        values.len() == n && next_values.len() == n && terminated.len() == n && ended.len() == n,
        "gae: every slice must have the rollout's length"
    );
    let mut adv = vec![0f32; n];
    let mut next_adv = 0.0f64;
    for t in (0..n).rev() {
        let boot = if terminated[t] {
            0.0
        } else {
            next_values[t] as f64
        };
        let delta = rewards[t] as f64 + gamma * boot - values[t] as f64;
        let carry = if ended[t] { 0.0 } else { next_adv };
        next_adv = delta + gamma * lambda * carry;
        adv[t] = next_adv as f32;
    }
    let returns = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, returns)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_three_steps() {
        // gamma 0.5, lambda 0.5, no episode end; bootstrap 4 after the last step.
        let (a, r) = gae(
            &[1.0, 2.0, 3.0],
            &[1.0, 1.0, 2.0],
            &[1.0, 2.0, 4.0],
            &[false; 3],
            &[false; 3],
            0.5,
            0.5,
        );
        // delta = [1 + 0.5 - 1, 2 + 1 - 1, 3 + 2 - 2] = [0.5, 2, 3]
        // A2 = 3, A1 = 2 + 0.25 * 3 = 2.75, A0 = 0.5 + 0.25 * 2.75 = 1.1875
        assert_eq!(a, vec![1.1875, 2.75, 3.0]);
        assert_eq!(r, vec![2.1875, 3.75, 5.0]);
    }

    #[test]
    fn termination_cuts_the_bootstrap_and_the_recursion() {
        // Step 1 terminates: its delta has no bootstrap, and A1 does not see step 2.
        let (a, _) = gae(
            &[1.0, 1.0, 1.0],
            &[0.0, 0.0, 0.0],
            &[10.0, 10.0, 10.0],
            &[false, true, false],
            &[false, true, false],
            0.9,
            1.0,
        );
        // delta = [1 + 9, 1, 1 + 9] = [10, 1, 10]; A2 = 10; A1 = 1; A0 = 10 + 0.9 * 1.
        assert!((a[2] - 10.0).abs() < 1e-6);
        assert!((a[1] - 1.0).abs() < 1e-6);
        assert!((a[0] - 10.9).abs() < 1e-6);
    }

    #[test]
    fn truncation_bootstraps_from_the_final_observation() {
        // Step 0 truncated with V(final) = 2: delta0 = 0 + 0.5 * 2 - 1 = 0, not crossing.
        let (a, _) = gae(
            &[0.0, 1.0],
            &[1.0, 0.0],
            &[2.0, 0.0],
            &[false, false],
            &[true, false],
            0.5,
            0.9,
        );
        assert!((a[0] - 0.0).abs() < 1e-7);
        assert!((a[1] - 1.0).abs() < 1e-7);
    }

    #[test]
    fn lambda_one_is_the_discounted_return_minus_the_value() {
        let rewards = [1.0f32, 0.5, -1.0, 2.0];
        let values = [0.3f32, -0.2, 0.8, 0.1];
        let mut next = values[1..].to_vec();
        next.push(0.7);
        let (a, _) = gae(&rewards, &values, &next, &[false; 4], &[false; 4], 0.9, 1.0);
        let g0 = 1.0 + 0.9 * 0.5 + -0.81 + 0.729 * 2.0 + 0.6561 * 0.7;
        assert!((a[0] as f64 - (g0 - 0.3)).abs() < 1e-5);
    }
}
