function resolve_and_write(X, system, H, N, dofs, weights, out_csv)
% Re-solves every continuation point of NLvib at its fixed excitation frequency with Newton on
% NLvib's own harmonic-balance residual and analytic Jacobian (HB_residual), to a residual
% below 1e-12, then writes per point: idx, Om, and for each output row of `weights`
% (one row per output, over the DOFs) its first-harmonic magnitude and its largest |y(t)|
% over a period (sampled at 4096 points), and the residual norm.
n = size(system.M, 1);
nout = size(weights, 1);
fid = fopen(out_csv, 'w');
hdr = 'idx,Om';
for j = 1:nout
  hdr = [hdr sprintf(',%s_a1,%s_max', dofs{j}, dofs{j})];
end
fprintf(fid, '%s,resnorm\n', hdr);
tau = 2*pi*(0:4095)'/4096;
for i = 1:size(X, 2)
  Om = X(end, i);
  x = X(1:end-1, i);
  for it = 1:30
    [R, dR] = HB_residual([x; Om], system, H, N, 'frf');
    if norm(R) < 1e-12
      break;
    end
    x = x - dR(:, 1:end-1) \ R;
  end
  R = HB_residual([x; Om], system, H, N, 'frf');
  fprintf(fid, '%d,%.17g', i, Om);
  for j = 1:nout
    w = weights(j, :)';
    y0 = w' * x(1:n);
    y = y0 * ones(size(tau));
    for k = 1:H
      c = w' * x(n*(2*k-1) + (1:n));
      s = w' * x(n*(2*k) + (1:n));
      y = y + c*cos(k*tau) + s*sin(k*tau);
      if k == 1
        a1 = sqrt(c^2 + s^2);
      end
    end
    fprintf(fid, ',%.17g,%.17g', a1, max(abs(y)));
  end
  fprintf(fid, ',%.3g\n', norm(R));
end
fclose(fid);
end
