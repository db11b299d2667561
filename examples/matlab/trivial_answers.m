function n = trivial_answers(export_dir, answers_dir)
% TRIVIAL_ANSWERS  Answer every instance of an exported uavfog-bench/1 with a trivial rule.
%
%   n = trivial_answers(export_dir, answers_dir) reads export_dir/index.json (written by
%   `uavfog bench export --out export_dir`) and writes answers_dir/<id>.json for each of
%   its n instances, in the answer format of uavfog's docs/bench.md:
%
%   - assignment: every task runs on its MD (all-local), each MD at the frequency that
%     minimizes its local cost c/f + eps*kappa_md*c*f^2, i.e. (1/(2 eps kappa_md))^(1/3)
%     clipped to [f_md_min, f_md_max]; channels and powers are unused (0);
%   - mission: the same decision, served from the UAV start (stop_cell [], no flight);
%   - path: the best-known path of export_dir/best-known (this example does not plan; it
%     shows how a path answer is read and written).
%
%   Each answer carries time_s, the seconds this function spent on it. Runs in MATLAB
%   (R2016b or later) and in Octave 7 or later. Indices in the files are 0-based.

  index = jsondecode(fileread(fullfile(export_dir, 'index.json')));
  if ~exist(answers_dir, 'dir')
    mkdir(answers_dir);
  end
  n = numel(index);
  for i = 1:n
    entry = index(i);
    started = tic;
    switch entry.kind
      case 'path'
        best = jsondecode(fileread(fullfile(export_dir, 'best-known', [entry.id '.json'])));
        answer = struct('path', best.path);
      case 'assignment'
        s = jsondecode(fileread(fullfile(export_dir, entry.scenario)));
        answer = struct('decision', all_local(s));
      case 'mission'
        s = jsondecode(fileread(fullfile(export_dir, entry.scenario)));
        answer = struct('stop_cell', [], 'decision', all_local(s));
      otherwise
        error('trivial_answers: unknown kind %s of %s', entry.kind, entry.id);
    end
    answer.time_s = toc(started);
    write_json(fullfile(answers_dir, [entry.id '.json']), answer);
  end
end

function d = all_local(s)
% Every task on its MD, each MD at its best local frequency (see the help above).
  p = s.params;
  n = numel(s.tasks);
  K = size(s.mds, 1);
  f = min(max((1 / (2 * p.eps * p.kappa_md))^(1/3), p.f_md_min), p.f_md_max);
  d = struct('site', {repmat({'MD'}, n, 1)}, 'channels', zeros(n, 1), 'p_md', zeros(K, 1), ...
             'f_md', f * ones(K, 1), 'p_uav', zeros(n, 1), 'f_uav', zeros(n, 1));
end

function write_json(path, value)
% The file is complete only once it is closed.
  fid = fopen(path, 'w');
  if fid < 0
    error('trivial_answers: cannot write %s', path);
  end
  fprintf(fid, '%s', jsonencode(value));
  fclose(fid);
end
