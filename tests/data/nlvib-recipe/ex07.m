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
% Octave's optimset does not take @fsolve (NLvib's default): its own options, spelled out.
solopt = optimset('Display', 'off', 'Jacobian', 'on', 'MaxIter', 50);
t0 = tic;
X = solve_and_continue(x0, @(Y) HB_residual(Y, sys, H, N, 'frf'), Om_s, Om_e, .005, struct(), {}, solopt);
printf('ex07: %d points in %.2f s of NLvib continuation\n', size(X, 2), toc(t0));
resolve_and_write(X, sys, H, N, {'dof1', 'dof2', 'dof3'}, eye(3), [outdir '/frc.csv']);
