% Times one fit in Octave with octave-control (bench/peers/run calls it):
%   octave-cli --no-gui -q octave_fit.m FILE arx NA NB        ARX, B from lag 1 (rigloop arx:NA,NB,1)
%   octave-cli --no-gui -q octave_fit.m FILE n4sid N S        n4sid of order N, horizon S (rigloop ss:N,horizon=S)
% Prints "fit_s SECONDS" (tic/toc around the fit only; reading the CSV is not counted) and
% "fit_cpu_s SECONDS" (cputime around the same fit: the process's CPU, unaffected by load).
pkg load control
args = argv ();
file = args{1}; method = args{2};
a = str2double (args{3}); b = str2double (args{4});
d = dlmread (file, ',', 1, 0);           % columns t, u, y after the header
dat = iddata (d(:, 3), d(:, 2), d(2, 1) - d(1, 1));
switch method
  case 'arx'
    c0 = cputime; tic; sys = arx (dat, 'na', a, 'nb', b, 'nk', 0); t = toc; c = cputime - c0;
  case 'n4sid'
    c0 = cputime; tic; sys = n4sid (dat, a, 's', b); t = toc; c = cputime - c0;
  otherwise
    error ('unknown method %s', method);
end
printf ('fit_s %.6f\n', t);
printf ('fit_cpu_s %.6f\n', c);
