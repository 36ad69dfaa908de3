% NLvib example 07 (three-DOF chain with two elastic dry friction elements, two cubic springs
% and a unilateral spring), with the example's parameters, harmonics, sample count,
% frequency range and continuation step.
mi = [1 1 1]; ki = [1 1 1 1]; di = .02*ki; Fex1 = [0; 1; 0];
knl = 20; muN = 1;
W1 = [1; 0; 0]; W2 = [-1; 1; 0];
nl{1} = struct('type', 'elasticDryFriction', 'stiffness', knl, 'friction_limit_force', muN, ...
  'ishysteretic', true, 'force_direction', W1);
nl{2} = struct('type', 'elasticDryFriction', 'stiffness', knl, 'friction_limit_force', muN, ...
  'ishysteretic', true, 'force_direction', W2);
nl{3} = struct('type', 'cubicSpring', 'stiffness', 1., 'force_direction', [0; 1; 0]);
nl{4} = struct('type', 'cubicSpring', 'stiffness', 1., 'force_direction', [0; -1; 1]);
nl{5} = struct('type', 'unilateralSpring', 'stiffness', 1., 'gap', .25, 'force_direction', [0; 0; 1]);
sys = ChainOfOscillators(mi, di, ki, nl, Fex1);
dKfric = knl*(W1*W1' + W2*W2');
H = 7; N = 2^10; Om_s = .5; Om_e = 2;
Q1 = (-Om_s^2*sys.M + 1i*Om_s*sys.D + sys.K + dKfric) \ Fex1;
x0 = zeros((2*H+1)*length(Q1), 1);
x0(length(Q1) + (1:2*length(Q1))) = [real(Q1); -imag(Q1)];
% NLvib's own continuation of this example (solve_and_continue with ds = 0.005) crawls at
% its minimum step near the fold at Omega ~ 1.655 and did not finish in 25 min here (one
% residual evaluation costs about 1 s under Octave, the Jenkins march being interpreted), so
% the curve is stepped in Omega instead: Newton with backtracking on NLvib's HB_residual at
% each Omega of 0.5:0.025:2, started from the previous solution (the first from the example's
% own initial guess), the step halved where Newton fails; where it fails below a step of
% 1e-3 (past the fold) the point restarts from the linear system with the stuck friction
% stiffness, and the sweep jumps to the lower branch.
oms = 0.5:0.025:2;
X = zeros(length(x0) + 1, length(oms));
x = x0;
om = oms(1);
t0 = tic;
for i = 1:length(oms)
  % Sub-steps in Omega from the last solution, halved when Newton fails.
  target = oms(i);
  h = target - om;
  while om < target - 1e-12 || i == 1
    try_om = min(om + h, target);
    [xn, ok, R] = newton_at(x, try_om, sys, H, N);
    if ok
      x = xn; om = try_om;
      if i == 1, break; end
    else
      h = h/2;
      if h < 1e-3
        % Past a fold: jump, as a sweep does, restarting at the target from the linear
        % system with the stuck friction stiffness.
        Ql = (-target^2*sys.M + 1i*target*sys.D + sys.K + dKfric) \ Fex1;
        xl = zeros(size(x0));
        xl(length(Ql) + (1:2*length(Ql))) = [real(Ql); -imag(Ql)];
        [xn, ok, R] = newton_at(xl, target, sys, H, N);
        if ~ok, error('ex07: no convergence at Om = %g', target); end
        x = xn; om = target;
      end
    end
  end
  X(:, i) = [x; om];
  printf('ex07: Om = %.4f, |R| = %.2e\n', om, norm(R));
end
printf('ex07: %d points in %.2f s\n', size(X, 2), toc(t0));
resolve_and_write(X, sys, H, N, {'dof1', 'dof2', 'dof3'}, eye(3), [outdir '/frc.csv']);
